"""The rosbags typestore: ROS 2 Jazzy standard types plus the gesture_hri_msgs types.

The custom types are parsed from their ``.msg`` files with
:func:`rosbags.typesys.get_types_from_msg`, so messages serialised here are
byte-compatible with the ``gesture_hri_msgs`` package built for rclpy (the
type-description hashes match those of the ROS build).
"""
import functools
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_PACKAGE = "gesture_hri_msgs"

_REPO_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / MSG_PACKAGE / "msg"


def _installed_share() -> list[Path]:
    """The package's share directory as the ament index has it (a ROS install), if it does."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return []
    try:
        return [Path(get_package_share_directory(MSG_PACKAGE)) / "msg"]
    except (PackageNotFoundError, ValueError, OSError):  # not indexed, or no AMENT_PREFIX_PATH
        return []


def msg_definition_dir() -> Path:
    """Directory holding the ``gesture_hri_msgs`` ``.msg`` files.

    The repository's ``msg_defs/gesture_hri_msgs/msg`` is used when present, else the
    installed ``<sys.prefix>/share/gesture_hri_msgs/msg``, else the package's share
    directory in the ament index (``AMENT_PREFIX_PATH``: a ROS install).
    """
    candidates = [_REPO_MSG_DIR, Path(sys.prefix) / "share" / MSG_PACKAGE / "msg", *_installed_share()]
    for candidate in candidates:
        if any(candidate.glob("*.msg")):
            return candidate
    searched = ", ".join(str(c) for c in candidates)
    raise FileNotFoundError(f"no {MSG_PACKAGE} .msg files found (searched {searched})")


@functools.lru_cache(maxsize=None)
def make_typestore() -> Typestore:
    """Typestore of ROS 2 Jazzy with every ``gesture_hri_msgs/msg/*`` type registered."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(msg_definition_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{MSG_PACKAGE}/msg/{path.stem}"))
    typestore.register(types)
    return typestore


def custom_msgtypes() -> list[str]:
    """Names of the ``gesture_hri_msgs`` message types, e.g. ``gesture_hri_msgs/msg/GloveFrame``."""
    return [f"{MSG_PACKAGE}/msg/{p.stem}" for p in sorted(msg_definition_dir().glob("*.msg"))]
