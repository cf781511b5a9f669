"""The graph's messages on the wire: CDR bytes to and from rosbags message objects.

rclpy turns every message into a Python message object field by field, with a type
check per field: for the 100-120 Hz topics (sensor frames, fused frames, motion
states, per-frame scores) that conversion costs more than the node's own work. The
per-frame topics are therefore taken and sent serialized (``raw=True``
subscriptions; ``Publisher.publish(bytes)``) and (de)serialized with the rosbags
typestore's generated CDR code (:mod:`gesture_hri.stream.typestore`, the same
types the bags use), several times faster. Byte-compatible with rclpy's
serializer (``test/test_wire.py``).

A decoded message is a rosbags dataclass with the ROS field names (``msg.header.stamp.sec``);
its primitive arrays are read-only numpy views of the received bytes: copy one before
changing it. A message that does not deserialize (truncated, wrong size) raises
:class:`MalformedMessage`.
"""
from __future__ import annotations

from rosbags.serde import SerdeError

from gesture_hri.stream.typestore import make_typestore


class MalformedMessage(ValueError):
    """Bytes that are not a message of the expected type."""


def typename(msg_type) -> str:
    """The ROS type name (``pkg/msg/Name``) of an rclpy message class."""
    package = msg_type.__module__.split(".", 1)[0]
    return f"{package}/msg/{msg_type.__name__}"


class Wire:
    """CDR codec of one message type: `decode` bytes to a message object, `encode` one to bytes, `new` to build one."""

    def __init__(self, msg_type):
        self.msg_type = msg_type
        self.typename = typename(msg_type)
        self._store = make_typestore()
        self._cls = self._store.types[self.typename]

    def decode(self, data: bytes):
        try:
            return self._store.deserialize_cdr(data, self.typename)
        except SerdeError as exc:
            raise MalformedMessage(str(exc)) from None

    def encode(self, msg) -> bytes:
        return bytes(self._store.serialize_cdr(msg, self.typename))

    def new(self, **fields):
        """A message object of this type (every field given, nested messages built with `message`)."""
        return self._cls(**fields)


def message(type_name: str, **fields):
    """A rosbags message object of any registered type, e.g. ``message('std_msgs/msg/Header', ...)``."""
    return make_typestore().types[type_name](**fields)


def stamp(ns: int):
    """A ``builtin_interfaces/Time`` message object from nanoseconds."""
    ns = int(ns)
    return _TIME(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(stamp_ns: int, frame_id: str):
    """A ``std_msgs/Header`` message object."""
    return _HEADER(stamp=stamp(stamp_ns), frame_id=frame_id)


_TIME = make_typestore().types["builtin_interfaces/msg/Time"]
_HEADER = make_typestore().types["std_msgs/msg/Header"]
