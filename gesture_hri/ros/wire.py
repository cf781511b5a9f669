"""The graph's messages on the wire: CDR bytes to and from rosbags message objects.

rclpy turns every message into a Python message object field by field, with a type
check per field: for the 100-120 Hz topics (sensor frames, fused frames, motion
states, per-frame scores) that conversion costs more than the node's own work. The
per-frame topics are therefore taken and sent serialized (``raw=True``
subscriptions; ``Publisher.publish(bytes)``) and (de)serialized with the rosbags
typestore's generated CDR code (:mod:`gesture_hri.stream.typestore`, the same
types the bags use), several times faster. Compatible with rclpy's serializer both
ways (``test/test_wire.py``; byte for byte up to the alignment padding, which rclpy
leaves uninitialised).

A decoded message is a rosbags dataclass with the ROS field names (``msg.header.stamp.sec``);
its primitive arrays are read-only numpy views of the received bytes: copy one before
changing it. A message that does not deserialize (truncated, wrong size) raises
:class:`MalformedMessage`.
"""
from __future__ import annotations

import functools
import struct

from rclpy.serialization import serialize_message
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
        self._msgdef = self._store.get_msgdef(self.typename)
        ours = [name for name, _ in self._msgdef.fields]
        theirs = list(msg_type.get_fields_and_field_types())
        if ours != theirs:
            raise TypeError(f"{self.typename}: the .msg definition the codec read has the fields {ours}, the built "
                            f"message type {theirs} (msg_defs/ out of date with the installed package?)")
        # rosbags generates a type's code on its first use (~10 ms): pay it here, not on the first live message
        self.encode(self.decode(serialize_message(msg_type())))

    def decode(self, data: bytes):
        """The message in ``data`` (CDR with its encapsulation header); bytes after it are ignored, as rclpy
        does (its serializer pads some messages), a short one is `MalformedMessage`."""
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise MalformedMessage(f"{self.typename}: not a CDR message (encapsulation {bytes(data[:2]).hex()})")
        deserialize = self._msgdef.deserialize_cdr_le if data[1] else self._msgdef.deserialize_cdr_be
        try:
            msg, _ = deserialize(memoryview(data)[4:], 0, self._cls, self._store)
        except (SerdeError, struct.error, UnicodeDecodeError, ValueError, IndexError) as exc:
            raise MalformedMessage(f"{self.typename}: {exc}") from None
        return msg

    def encode(self, msg) -> bytes:
        return bytes(self._store.serialize_cdr(msg, self.typename))

    def new(self, **fields):
        """A message object of this type (every field given, nested messages built with `message`)."""
        return self._cls(**fields)

    def pack(self, **fields) -> bytes:
        """The bytes of a new message with ``fields`` (`encode` of `new`): what a node publishes."""
        return self.encode(self._cls(**fields))


@functools.lru_cache(maxsize=None)
def _message_class(type_name: str):
    return make_typestore().types[type_name]


def message(type_name: str, **fields):
    """A rosbags message object of any registered type, e.g. ``message('std_msgs/msg/Header', ...)``."""
    return _message_class(type_name)(**fields)


def stamp(ns: int):
    """A ``builtin_interfaces/Time`` message object from nanoseconds."""
    ns = int(ns)
    return message("builtin_interfaces/msg/Time", sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(stamp_ns: int, frame_id: str):
    """A ``std_msgs/Header`` message object."""
    return message("std_msgs/msg/Header", stamp=stamp(stamp_ns), frame_id=frame_id)
