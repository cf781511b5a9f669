"""Tracker channels <-> ROS pose conversions (cm/deg Euler ZYX <-> m/quaternion) and stamps."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesture_hri.stream.conversions import (
    circular_mean_degrees, euler_to_quaternion, ns_to_stamp, pose_to_tracker, quaternion_to_euler, stamp_to_ns, tracker_to_pose,
    unwrap_degrees, wrap_degrees,
)


def random_tracker(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-150, 150, (n, 3)), rng.uniform(-180, 180, n),
                            rng.uniform(-89.9, 89.9, n), rng.uniform(-180, 180, n)])


def test_pose_round_trip_is_exact():
    tracker = random_tracker(500)
    position_m, quaternion = tracker_to_pose(tracker)
    np.testing.assert_allclose(position_m, tracker[:, :3] / 100.0)
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=1), 1.0)
    back = pose_to_tracker(position_m, quaternion)
    np.testing.assert_allclose(back[:, :3], tracker[:, :3], atol=1e-12)
    np.testing.assert_allclose(wrap_degrees(back[:, 3:] - tracker[:, 3:]), 0.0, atol=1e-9)
    single = pose_to_tracker(*tracker_to_pose(tracker[0]))
    assert single.shape == (6,)


def test_convention_is_intrinsic_zyx():
    q = euler_to_quaternion(90.0, 0.0, 0.0)
    np.testing.assert_allclose(Rotation.from_quat(q).apply([1.0, 0, 0]), [0, 1.0, 0], atol=1e-12)
    q = euler_to_quaternion(90.0, 30.0, 10.0)
    expected = Rotation.from_euler("z", 90, degrees=True) * Rotation.from_euler("y", 30, degrees=True) \
        * Rotation.from_euler("x", 10, degrees=True)
    assert Rotation.from_quat(q).approx_equal(expected, atol=1e-12)


def test_yaw_reference_keeps_yaw_continuous():
    yaw = np.linspace(150.0, 250.0, 41)  # crosses 180
    q = euler_to_quaternion(yaw, 20.0, -30.0)
    free = quaternion_to_euler(q)[:, 0]
    assert free.min() >= -180 and free.max() < 180 and np.abs(np.diff(free)).max() > 300
    followed = [yaw[0]]
    for quat in q[1:]:
        followed.append(quaternion_to_euler(quat, yaw_reference=followed[-1])[0])
    np.testing.assert_allclose(followed, yaw, atol=1e-9)
    np.testing.assert_allclose(unwrap_degrees(free), yaw, atol=1e-9)


@pytest.mark.parametrize("pitch", [90.0, -90.0])
def test_gimbal_lock_keeps_the_rotation_and_the_reference_yaw(pitch):
    q = euler_to_quaternion(40.0, pitch, 25.0)
    yaw, p, roll = quaternion_to_euler(q, yaw_reference=37.0)
    assert yaw == pytest.approx(37.0) and p == pytest.approx(pitch)
    assert Rotation.from_quat(euler_to_quaternion(yaw, p, roll)).approx_equal(Rotation.from_quat(q), atol=1e-9)


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="6 channels"):
        tracker_to_pose(np.zeros(5))
    with pytest.raises(ValueError, match="non-zero"):
        quaternion_to_euler([0.0, 0.0, 0.0, 0.0])


def test_circular_mean_of_angles_is_wrapped_and_per_axis():
    assert circular_mean_degrees([179.0, -179.0]) == pytest.approx(-180.0)
    assert circular_mean_degrees([350.0, 10.0]) == pytest.approx(0.0, abs=1e-12)
    assert circular_mean_degrees([370.0, 372.0]) == pytest.approx(11.0)  # wrapped to [-180, 180)
    np.testing.assert_allclose(circular_mean_degrees(np.array([[10.0, 170.0], [20.0, -170.0]])), [15.0, -180.0])
    np.testing.assert_allclose(circular_mean_degrees(np.array([[10.0, 20.0], [170.0, -170.0]]), axis=1),
                               [15.0, -180.0])


def test_stamps():
    assert ns_to_stamp(1_700_000_000_123_456_789) == (1_700_000_000, 123_456_789)
    assert stamp_to_ns(*ns_to_stamp(5)) == 5


def test_matches_the_uc2017_quaternion_file(uc2017_dir):
    """The euler file's angles, converted here, give the quaternion file's orientation (subjects 3-7)."""
    h5py = pytest.importorskip("h5py")
    from gesture_hri.data.locate import static_file

    euler_path, quat_path = static_file(uc2017_dir), static_file(uc2017_dir, euler=False)
    with h5py.File(euler_path) as f, h5py.File(quat_path) as g:
        euler, quat, users = np.asarray(f["Predictors"]).T, np.asarray(g["Predictors"]).T, np.asarray(f["User"]).ravel()
    full = users >= 3
    ours = tracker_to_pose(euler[full, :6])[1]
    theirs = quat[full][:, [4, 5, 6, 3]]  # file stores w, x, y, z
    same = np.minimum(np.abs(ours - theirs).max(axis=1), np.abs(ours + theirs).max(axis=1))
    assert same.max() < 1e-9


def test_single_pose_fast_path_equals_the_general_conversion():
    rng = np.random.default_rng(5)
    quaternions = rng.normal(size=(500, 4))
    references = rng.uniform(-720, 720, size=500)
    for q, ref in zip(quaternions, references):
        for reference in (None, ref):
            fast = pose_to_tracker([0.1, 0.2, 0.3], q, yaw_reference=reference)
            general = np.concatenate([[10.0, 20.0, 30.0], quaternion_to_euler(q / np.linalg.norm(q), reference)])
            np.testing.assert_allclose(fast, general, atol=1e-7)
