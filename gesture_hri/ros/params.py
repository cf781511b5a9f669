"""Parameter declaration helpers: every parameter gets a default and a description.

:func:`declare` declares one; a node with many keeps one schema (a tuple of :class:`Param`:
name, default - whose type is the parameter's type -, description, range, read-only) and
declares it with :func:`declare_schema`.
"""
import difflib
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def declare(node, name, default, description, *, read_only=False, range_=None):
    """Declare ``name`` on ``node`` with a descriptor and return its current value.

    ``range_`` is an optional ``(low, high)``, inclusive: an integer range for an int default,
    else a floating-point range.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if range_ is not None and isinstance(default, int) and not isinstance(default, bool):
        descriptor.integer_range = [IntegerRange(from_value=int(range_[0]), to_value=int(range_[1]), step=1)]
    elif range_ is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float(range_[0]), to_value=float(range_[1]), step=0.0)
        ]
    return node.declare_parameter(name, default, descriptor).value


@dataclass(frozen=True)
class Param:
    """One parameter of a node's schema; ``read_only`` for what is only read at start-up."""

    name: str
    default: object
    description: str
    range_: tuple | None = None
    read_only: bool = False


def declare_schema(node, schema) -> dict:
    """Declare every :class:`Param` of ``schema`` on ``node``; return ``{name: value}``."""
    return {p.name: declare(node, p.name, p.default, p.description, read_only=p.read_only, range_=p.range_)
            for p in schema}


def parameter_values(node, changes=()) -> dict:
    """``{name: value}`` of every parameter of ``node``, with ``changes`` (rclpy Parameters being set) applied:
    what an on-set callback validates as a whole."""
    values = {name: p.value for name, p in node.get_parameters_by_prefix("").items()}
    values.update({p.name: p.value for p in changes})
    return values


# Overrides every rclpy node may be given (use_sim_time is declared by rclpy itself; QoS overrides are read by
# publishers and subscriptions, not declared as parameters).
_ANY_NODE = ("use_sim_time",)
_ANY_NODE_PREFIXES = ("qos_overrides.",)


def check_overrides(nodes) -> None:
    """Raise ValueError (its ``node`` the node concerned) for a parameter given to one of ``nodes``
    (``--params-file``, ``-p``) that it did not declare and no other of them declares either: rclpy ignores
    such an override, so a misspelled name would run with the default. (In a group a plain ``-p`` or a ``/**``
    section reaches every node: a name some node of the group has is that node's.)"""
    declared = {name for node in nodes for name in node.get_parameters_by_prefix("")}
    for node in nodes:
        given = getattr(node, "_parameter_overrides", {})  # rclpy's: what the node was given for itself
        unknown = sorted(name for name in given if name not in _ANY_NODE
                         and not name.startswith(_ANY_NODE_PREFIXES) and name not in declared)
        if not unknown:
            continue
        own = sorted(node.get_parameters_by_prefix("").keys())
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, own, n=1)
            hints.append(f"'{name}'" + (f" (did you mean '{close[0]}'?)" if close else ""))
        exc = ValueError(f"no parameter {', '.join(hints)} on this node; its parameters: {', '.join(own)}")
        exc.node = node  # named in the error line (also when renamed: __node:=...)
        raise exc
