"""Conversions between ROS time messages and seconds / nanoseconds."""
from builtin_interfaces.msg import Time


def to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def from_ns(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def from_sec(seconds: float) -> Time:
    return from_ns(int(round(seconds * 1e9)))
