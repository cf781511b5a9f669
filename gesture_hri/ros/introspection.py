"""Message classes by type name and messages as plain data (what rosidl_runtime_py offers, which the wheels lack)."""
import importlib
import math

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def message_class(type_name: str):
    """``"geometry_msgs/msg/PoseStamped"`` -> the Python message class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise ValueError(f"not a message type name: {type_name!r}")
    package, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"unknown message type {type_name!r}: {exc}") from None


def message_to_data(msg):
    """A message as nested dicts / lists of plain Python values (for YAML or JSON)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_data(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or hasattr(msg, "tolist"):
        values = msg.tolist() if hasattr(msg, "tolist") else list(msg)
        return [message_to_data(v) for v in values]
    if isinstance(msg, float) and not math.isfinite(msg):
        return str(msg)
    if isinstance(msg, bytes):
        return list(msg)
    return msg


def subscription_qos(node, topic: str, depth: int = 1000) -> QoSProfile:
    """A QoS that matches every current publisher of ``topic`` without loss where they allow it.

    Reliable when all publishers are reliable (else best effort), transient local
    when all publishers are.
    """
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
