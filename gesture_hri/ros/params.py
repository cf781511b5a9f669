"""Parameter declaration helper: every parameter gets a default and a description."""
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor


def declare(node, name, default, description, *, read_only=False, range_=None):
    """Declare ``name`` on ``node`` with a descriptor and return its current value.

    ``range_`` is an optional ``(low, high)`` for floating-point parameters.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if range_ is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float(range_[0]), to_value=float(range_[1]), step=0.0)
        ]
    return node.declare_parameter(name, default, descriptor).value
