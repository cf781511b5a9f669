"""When a control loop may slow down: nothing has moved for a while; back to full rate on any input.

The simulated arm's loop (iiwa_sim) steps the physics and the servo at ``control_rate``; with the
arm still, asked for no motion and the scene at rest, those periods change nothing, so the loop
runs at a lower idle rate until an input (a command, a gripper or scene change) or anything
moving brings it back. Pure logic: the node applies the periods.
"""
from __future__ import annotations

IDLE_AFTER_S = 0.5  # s of nothing moving before the loop may slow down


class IdleRate:
    """Tracks whether a loop is idle: `observe` each period, `wake` on each input."""

    def __init__(self, after_s: float = IDLE_AFTER_S):
        if not after_s >= 0:
            raise ValueError(f"after_s must be >= 0, got {after_s!r}")
        self.after_s = float(after_s)
        self.idle = False
        self._quiet_since: float | None = None

    def observe(self, now: float, quiet: bool) -> bool | None:
        """One period at time ``now`` (s) in which nothing moved (``quiet``) or something did.

        Returns True when the loop becomes idle, False when it stops being idle, None when nothing changes.
        """
        if not quiet:
            return False if self.wake() else None
        if self._quiet_since is None:
            self._quiet_since = now
        if not self.idle and now - self._quiet_since >= self.after_s:
            self.idle = True
            return True
        return None

    def wake(self) -> bool:
        """An input that may move something: not idle from now on (the quiet time restarts); True if it was."""
        was, self.idle, self._quiet_since = self.idle, False, None
        return was
