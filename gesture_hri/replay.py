"""Recorded sensor streams and their real-time replay schedule (no ROS).

A :class:`Recording` holds the glove and tracker streams of a session as arrays,
loaded from a rosbag2 bag or composed on the fly from a scenario. A
:class:`ReplayClock` maps recorded sensor times to wall-clock publication times
at a rate factor, and to output stamps that keep the recorded spacing, shifted so
that at rate 1 a frame is stamped with the time it is published.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Recording:
    """Glove and tracker streams (tracker channels in cm / degrees, as in UC2017)."""

    glove_stamps_ns: np.ndarray  # (n,) int64
    glove: np.ndarray  # (n, 22)
    tracker_stamps_ns: np.ndarray  # (m,) int64
    tracker: np.ndarray  # (m, 6) x, y, z, yaw, pitch, roll
    truth: list = field(default_factory=list)  # per glove frame: dict of GroundTruth fields
    source: str = ""

    @property
    def t0_ns(self) -> int:
        """The first sensor time of either stream: the common origin of both drivers."""
        firsts = [int(s[0]) for s in (self.glove_stamps_ns, self.tracker_stamps_ns) if len(s)]
        return min(firsts) if firsts else 0

    @property
    def duration_s(self) -> float:
        lasts = [int(s[-1]) for s in (self.glove_stamps_ns, self.tracker_stamps_ns) if len(s)]
        return (max(lasts) - self.t0_ns) * 1e-9 if lasts else 0.0


def load_recording(bag: str | Path | None = None, scenario: str | Path | None = None,
                   data_dir: str | Path | None = None) -> Recording:
    """Load a recording from a bag, or compose one from a scenario (exactly one of them)."""
    if (bag is None) == (scenario is None):
        raise ValueError("give exactly one of bag or scenario")
    if bag is not None:
        from gesture_hri.stream.recording_io import recording_from_bag

        return recording_from_bag(bag)
    from gesture_hri.stream.recording_io import recording_from_scenario

    return recording_from_scenario(scenario, data_dir)


@dataclass(frozen=True)
class ReplayClock:
    """Maps recorded times to wall-clock publication times and output stamps."""

    t0_ns: int  # recorded time of the first frame
    start_wall_ns: int  # wall time at which the frame at t0 is published
    rate: float = 1.0  # replay speed factor (> 0)
    stamp_start_ns: int | None = None  # stamp of the frame at t0 (default: start_wall_ns)

    def __post_init__(self):
        if not self.rate > 0:
            raise ValueError(f"rate must be > 0, got {self.rate}")

    def due_ns(self, stamp_ns: int) -> int:
        """Wall time at which the frame recorded at ``stamp_ns`` is published."""
        return self.start_wall_ns + int((stamp_ns - self.t0_ns) / self.rate)

    def out_stamp_ns(self, stamp_ns: int) -> int:
        """Stamp the frame carries: the recorded spacing, shifted to the replay start."""
        origin = self.start_wall_ns if self.stamp_start_ns is None else self.stamp_start_ns
        return origin + (stamp_ns - self.t0_ns)

    def next_loop(self, loop_ns: int) -> "ReplayClock":
        """The clock of the next pass of a looped replay that restarts ``loop_ns`` of recorded time later."""
        return ReplayClock(self.t0_ns, self.start_wall_ns + int(loop_ns / self.rate), self.rate,
                           self.out_stamp_ns(self.t0_ns) + loop_ns)


def sleep_until(wall_ns: int, stop=lambda: False, spin_ns: int = 100_000) -> bool:
    """Sleep until ``time.time_ns() >= wall_ns`` (coarse sleep, then a short busy wait).

    ``spin_ns``: the busy wait. A sleep overshoots by about 0.2 ms here; 0.1 ms of busy wait halves
    that for a third of the CPU of 0.3 ms (1.1 % instead of 2.7 % of a core per 100 Hz stream, a one-off
    measurement on the 2-core VM).

    Returns False if ``stop()`` became true first.
    """
    while True:
        if stop():
            return False
        remaining = wall_ns - time.time_ns()
        if remaining <= 0:
            return True
        if remaining > spin_ns:
            time.sleep(min(remaining - spin_ns, 50_000_000) * 1e-9)
