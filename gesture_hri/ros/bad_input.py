"""Bad incoming messages in a node: counted, logged throttled per cause, never silently lost.

rclpy's ``throttle_duration_sec`` throttles a call site: a flood of one kind of bad
message would hide the first of another kind. :class:`DropLog` logs the first drop
of each cause at once, then at most one line per cause and period, saying how many
drops of that cause the period held. :func:`subscribe_checked` subscribes to the
serialized messages and deserializes them itself, because rmw drops a message that
fails to deserialize (a truncated array) without a word; the callback gets the
message decoded by :class:`gesture_hri.ros.wire.Wire` (a rosbags message object with
the ROS field names, its arrays read-only: much cheaper than rclpy's conversion).
"""
from __future__ import annotations

import time
from collections import Counter

from gesture_hri.ros.wire import MalformedMessage, Wire


class DropLog:
    """Counts drops by cause (``counts``) and logs them on ``logger``, at most once per ``period_s`` per cause."""

    def __init__(self, logger, period_s: float = 5.0, clock=time.monotonic):
        self.logger, self.period_s, self.clock = logger, float(period_s), clock
        self.counts: Counter[str] = Counter()
        self._last: dict[str, float] = {}
        self._held: Counter[str] = Counter()

    def drop(self, cause: str, what: str) -> None:
        """Count a dropped message of ``cause`` and `warn` about it (``what`` says what was dropped)."""
        self.note(cause, f"dropped {what}")

    def note(self, cause: str, message: str) -> None:
        """Count an event of ``cause`` (a drop, a resynchronisation) and `warn` about it."""
        self.counts[cause] += 1
        self.warn(cause, message)

    def malformed(self, cause: str, what: str):
        """An ``on_malformed`` for :func:`subscribe_checked` that drops the message as ``cause``."""
        return lambda exc: self.drop(cause, f"a {what} that does not deserialize (truncated?): {exc}")

    def warn(self, cause: str, message) -> bool:
        """Log ``message`` about ``cause`` unless one was logged within the period; True if logged.

        ``message`` may be a function giving the text: in a flood it is formatted only when logged.
        """
        now = self.clock()
        last = self._last.get(cause)
        if last is not None and now - last < self.period_s:
            self._held[cause] += 1
            return False
        held = self._held.pop(cause, 0)
        more = f" ({held} more since the last report)" if held else ""
        text = message() if callable(message) else message
        self.logger.warning(f"{text} [{cause}]{more}")
        self._last[cause] = now
        return True


def subscribe_checked(node, msg_type, topic: str, callback, qos_profile, on_malformed):
    """``node.create_subscription``, but a message that does not deserialize calls ``on_malformed(error)``;
    ``callback`` gets the message as :meth:`Wire.decode` gives it."""
    wire = Wire(msg_type)

    def on_serialized(data: bytes):
        try:
            msg = wire.decode(data)
        except MalformedMessage as exc:
            on_malformed(exc)
            return
        callback(msg)

    return node.create_subscription(msg_type, topic, on_serialized, qos_profile, raw=True)
