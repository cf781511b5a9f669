"""Conversions between the 6 tracker channels and a ROS pose, and between time formats.

The UC2017 tracker channels are position x, y, z in centimetres and the
orientation as intrinsic Z-Y-X Euler angles yaw, pitch, roll in degrees
(``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``; scipy's ``"ZYX"`` sequence, which
matches the quaternion file of the dataset). A ``geometry_msgs/Pose`` holds
the position in metres and the orientation as a unit quaternion (x, y, z, w).

Plain numbers and numpy arrays only: ROS nodes and offline code share this module.
"""
import math
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

CM_PER_M = 100.0
NS_PER_S = 1_000_000_000
EULER_SEQUENCE = "ZYX"

# |pitch| above this many degrees counts as gimbal lock (yaw and roll coupled).
_GIMBAL_PITCH_DEG = 90.0 - 1e-6


def wrap_degrees(angle):
    """Wrap angles (degrees) to [-180, 180)."""
    return (np.asarray(angle, dtype=float) + 180.0) % 360.0 - 180.0


def unwrap_degrees(angle, axis: int = 0):
    """Remove 360-degree jumps along ``axis`` so that consecutive angles differ by < 180."""
    return np.unwrap(np.asarray(angle, dtype=float), period=360.0, axis=axis)


def circular_mean_degrees(angle, axis: int = 0):
    """Mean of angles (degrees) as directions, wrapped to [-180, 180): the mean of 179 and -179 is -180, not 0."""
    a = np.radians(np.asarray(angle, dtype=float))
    return wrap_degrees(np.degrees(np.arctan2(np.sin(a).mean(axis=axis), np.cos(a).mean(axis=axis))))


def euler_to_quaternion(yaw, pitch, roll) -> np.ndarray:
    """Quaternion(s) (x, y, z, w) of intrinsic Z-Y-X Euler angles in degrees; broadcasts."""
    angles = np.stack(np.broadcast_arrays(yaw, pitch, roll), axis=-1).astype(float)
    return Rotation.from_euler(EULER_SEQUENCE, angles.reshape(-1, 3), degrees=True).as_quat().reshape(
        angles.shape[:-1] + (4,)
    )


def quaternion_to_euler(quaternion, yaw_reference=None) -> np.ndarray:
    """Intrinsic Z-Y-X Euler angles (yaw, pitch, roll) in degrees of quaternion(s) (x, y, z, w).

    Pitch lies in [-90, 90], roll in [-180, 180). Without ``yaw_reference`` yaw
    lies in [-180, 180); with it, yaw is the equivalent angle within 180 degrees
    of the reference (use the previous frame's yaw to keep a stream unwrapped).
    At gimbal lock (pitch = +/-90) yaw and roll are coupled: yaw is set to the
    reference (0 without one) and roll carries the rest of the rotation.
    """
    quaternion = np.asarray(quaternion, dtype=float)
    flat = quaternion.reshape(-1, 4)
    norms = np.linalg.norm(flat, axis=1)
    if not np.all(norms > 1e-9) or not np.all(np.isfinite(flat)):
        raise ValueError("quaternion_to_euler: quaternions must be finite and non-zero")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Gimbal lock detected")
        angles = Rotation.from_quat(flat).as_euler(EULER_SEQUENCE, degrees=True)
    reference = np.zeros(len(flat)) if yaw_reference is None else np.broadcast_to(
        np.asarray(yaw_reference, dtype=float), quaternion.shape[:-1]
    ).reshape(-1)
    yaw, pitch, roll = angles[:, 0], angles[:, 1], angles[:, 2]
    locked = np.abs(pitch) >= _GIMBAL_PITCH_DEG
    # Only yaw - roll (pitch +90) or yaw + roll (pitch -90) is defined there.
    sign = np.sign(pitch)
    coupled = yaw - sign * roll
    yaw = np.where(locked, reference, yaw)
    roll = np.where(locked, wrap_degrees(sign * (reference - coupled)), wrap_degrees(roll))
    if yaw_reference is None:
        yaw = wrap_degrees(yaw)
    else:
        yaw = reference + wrap_degrees(yaw - reference)
    return np.stack([yaw, pitch, roll], axis=-1).reshape(quaternion.shape[:-1] + (3,))


def tracker_to_pose(tracker) -> tuple[np.ndarray, np.ndarray]:
    """(position in metres, quaternion x y z w) of tracker channels (x y z cm, yaw pitch roll deg).

    ``tracker`` has shape (6,) or (n, 6); outputs have shapes (..., 3) and (..., 4).
    """
    tracker = np.asarray(tracker, dtype=float)
    if tracker.shape[-1] != 6:
        raise ValueError(f"tracker_to_pose: expected 6 channels, got shape {tracker.shape}")
    position_m = tracker[..., 0:3] / CM_PER_M
    quaternion = euler_to_quaternion(tracker[..., 3], tracker[..., 4], tracker[..., 5])
    return position_m, quaternion


def pose_to_tracker(position_m, quaternion, yaw_reference=None) -> np.ndarray:
    """Tracker channels (x y z cm, yaw pitch roll deg) of a pose; the exact inverse of :func:`tracker_to_pose`.

    See :func:`quaternion_to_euler` for ``yaw_reference`` and gimbal lock.
    """
    position_cm = np.asarray(position_m, dtype=float) * CM_PER_M
    angles = _single_quaternion_to_euler(quaternion, yaw_reference)
    if angles is None:
        angles = quaternion_to_euler(quaternion, yaw_reference)
    return np.concatenate([position_cm, angles], axis=-1)


def _single_quaternion_to_euler(quaternion, yaw_reference):
    """Fast scalar path of :func:`quaternion_to_euler` for one pose away from gimbal lock (None otherwise).

    The fusion node converts every tracker message; this avoids scipy's per-call overhead.
    """
    if len(quaternion) != 4 or (yaw_reference is not None and np.ndim(yaw_reference) != 0):
        return None
    try:
        x, y, z, w = (float(v) for v in quaternion)
    except (TypeError, ValueError):
        return None
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(norm) and norm > 1e-9):
        return None  # the general path raises the error
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    sin_pitch = 2.0 * (w * y - z * x)
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, sin_pitch))))
    if abs(pitch) > 89.0:
        return None
    yaw = math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    roll = math.degrees(math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)))
    roll = (roll + 180.0) % 360.0 - 180.0
    if yaw_reference is None:
        yaw = (yaw + 180.0) % 360.0 - 180.0
    else:
        reference = float(yaw_reference)
        yaw = reference + ((yaw - reference + 180.0) % 360.0 - 180.0)
    return np.array([yaw, pitch, roll])


def ns_to_stamp(stamp_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a time in integer nanoseconds (as builtin_interfaces/Time holds it)."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return sec, nanosec


def stamp_to_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (sec, nanosec)."""
    return int(sec) * NS_PER_S + int(nanosec)
