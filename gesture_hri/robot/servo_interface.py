"""What the task manager and the servo must agree on: frame names and speed limits, defined once.

The servo (``iiwa_sim``, :class:`gesture_hri.robot.jog_controller.JogParameters`) owns these
values: they are its parameters. The task manager declares none of them; at start-up it reads
them from the servo's parameter service (:func:`from_parameters`) and refuses to start when
its own jog speeds exceed the servo's limits. The servo clamps every command to its limits
anyway, also after a limit was lowered at run time.
"""
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class ServoInterface:
    """Frame names the servo accepts on commands, and its speed limits (m/s, rad/s)."""

    base_frame: str = "lbr_iiwa_link_0"
    tool_frame: str = "tool0"
    max_linear_speed: float = 0.25
    max_angular_speed: float = 1.0

    def __post_init__(self):
        if not (self.base_frame and self.tool_frame) or self.base_frame == self.tool_frame:
            raise ValueError(f"base_frame {self.base_frame!r} and tool_frame {self.tool_frame!r} must be two "
                             "different, non-empty frame names")
        for name in ("max_linear_speed", "max_angular_speed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < float("inf"):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


SHARED_NAMES = tuple(f.name for f in fields(ServoInterface))
DEFAULT = ServoInterface()


def from_parameters(values: dict, source: str = "the servo") -> ServoInterface:
    """The interface from a ``{name: value}`` of the servo's parameters (a missing one is an error)."""
    missing = [name for name in SHARED_NAMES if values.get(name) is None]
    if missing:
        raise ValueError(f"{source} has no parameter {', '.join(missing)}")
    return ServoInterface(**{name: values[name] for name in SHARED_NAMES})
