"""Rejected inputs counted by cause, with a log budget per cause (one line per cause per period)."""


class RejectionCounter:
    """Counts rejections by cause; :meth:`add` says when a log line is due for that cause.

    The first rejection of a cause is logged at once; later ones of the same cause at most
    once per ``period`` (seconds on the caller's clock), with the number since the last line.
    Causes are short fixed keys (``future_stamp``), never values, so a flood of distinct
    values cannot defeat the throttle.
    """

    def __init__(self, period: float = 1.0):
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period}")
        self.period = float(period)
        self.totals: dict[str, int] = {}
        self._since_line: dict[str, int] = {}
        self._last_line: dict[str, float] = {}

    def add(self, cause: str, now: float) -> int | None:
        """Count one rejection; return how many of ``cause`` the due log line stands for, else None."""
        self.totals[cause] = self.totals.get(cause, 0) + 1
        self._since_line[cause] = self._since_line.get(cause, 0) + 1
        last = self._last_line.get(cause)
        if last is not None and now - last < self.period:
            return None
        self._last_line[cause] = now
        return self._since_line.pop(cause)

    def summary(self) -> str:
        """``"future_stamp 200, unknown_frame 3"`` (sorted by cause), or ``"none"``."""
        return ", ".join(f"{cause} {n}" for cause, n in sorted(self.totals.items())) or "none"
