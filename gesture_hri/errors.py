"""Errors a user can fix (bad file, directory, bag, parameter): one clear line, the traceback only when debugging.

Every `gesture-hri` sub-command and every node report them the same way: one line
``<prog>: error: <message>`` on stderr and exit status 1. With ``GESTURE_HRI_DEBUG=1``
in the environment (``gesture-hri --debug`` sets it) the traceback follows. Other
exceptions are bugs and keep their traceback.
"""
from __future__ import annotations

import os
import sys
import traceback

DEBUG_ENV = "GESTURE_HRI_DEBUG"
EXIT_USER_ERROR = 1

# Error classes that are not ValueError / OSError, by module: looked up only once their
# module is loaded (an error of a module never imported cannot have been raised), so that
# catching them costs no import.
_OTHER_USER_ERRORS = (
    ("gesture_hri.recognition.persistence", "ModelFormatError"),
    ("gesture_hri.stream.bag", "BagError"),
    ("gesture_hri.data.fetch", "FetchError"),
    ("rclpy.exceptions", "ParameterException"),
    ("rclpy._rclpy_pybind11", "RCLError"),  # e.g. rclpy.init on a --params-file that does not parse
)


def debug_enabled() -> bool:
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def user_errors() -> tuple[type[BaseException], ...]:
    """The exception classes reported as one line (see the module docstring)."""
    found = [getattr(sys.modules[module], name, None) for module, name in _OTHER_USER_ERRORS
             if module in sys.modules]
    return (ValueError, OSError, *(cls for cls in found if isinstance(cls, type)))


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (a YAML or HDF5 error's own newlines and indents folded)."""
    return " ".join((str(exc) or type(exc).__name__).split())


def print_error(exc: BaseException) -> None:
    """``error: <message>`` on one line on stderr (the traceback first when debugging)."""
    if debug_enabled():
        traceback.print_exception(exc)
    print(f"error: {one_line(exc)}", file=sys.stderr)


def report_user_error(prog: str, exc: BaseException) -> int:
    """Print ``exc`` as one line (plus its traceback when debugging); the exit status to use."""
    print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
    if debug_enabled():
        traceback.print_exception(exc)
    return EXIT_USER_ERROR
