"""Type checks of a parameter dataclass's fields, as a ROS node's typed parameters make them."""
import math
from dataclasses import fields


def check_field_types(params, what: str = "") -> None:
    """ValueError (``what`` + the field's name) unless every float field holds a finite number, every int field an
    integer and every bool field true or false (a bool is no number, 70.0 no frame count, 1 no flag)."""
    for f in fields(params):
        value, kind = getattr(params, f.name), f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        if kind == "float" and (isinstance(value, bool) or not isinstance(value, (int, float))
                                or not math.isfinite(value)):
            raise ValueError(f"{what}{f.name} must be a finite number, got {value!r}")
        if kind == "int" and (isinstance(value, bool) or not isinstance(value, int)):
            raise ValueError(f"{what}{f.name} must be an integer, got {value!r}")
        if kind == "bool" and not isinstance(value, bool):
            raise ValueError(f"{what}{f.name} must be true or false, got {value!r}")
