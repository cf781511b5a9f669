"""UC2017 loaders: the shared static files, the verified channel conventions, bad files, DG layout, discovery."""
import subprocess
import sys

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesture_hri import channels
from gesture_hri.data import locate
from gesture_hri.data.locate import DataNotFoundError, dynamic_file, find_data_dir, static_file
from gesture_hri.data.uc2017 import (
    DynamicSet, UC2017Error, file_kind, load_dynamic, load_static, quaternion_frames_to_euler, sample_length,
    save_dynamic,
)


@pytest.fixture(scope="module")
def data_dir(uc2017_dir):
    return uc2017_dir


@pytest.fixture(scope="module")
def euler(data_dir):
    return load_static(static_file(data_dir, euler=True))


@pytest.fixture(scope="module")
def quat(data_dir):
    return load_static(static_file(data_dir, euler=False))


def _raw_quaternion_frames(data_dir):
    with h5py.File(static_file(data_dir, euler=False), "r") as f:
        return f["Predictors"][()].T


def _angle_diff(a, b):
    return np.abs((a - b + 180.0) % 360.0 - 180.0)


# --- the shared static files -------------------------------------------------------------

def test_static_euler_counts_and_types(euler):
    assert euler.frames.shape == (2280, channels.N_CHANNELS) and euler.frames.dtype == np.float64
    assert euler.labels.dtype == np.int64 and euler.subjects.dtype == np.int64
    assert np.array_equal(np.unique(euler.labels), np.arange(1, 25))
    assert np.all(np.bincount(euler.labels)[1:] == 95)
    subjects, counts = np.unique(euler.subjects, return_counts=True)
    assert subjects.tolist() == [1, 2, 3, 4, 5, 6, 7]
    assert counts.tolist() == [600, 600, 360, 240, 240, 120, 120]
    assert euler.class_names[0] == "SG1" and euler.class_names[23] == "SG24" and len(euler.class_names) == 24


def test_static_spot_values(euler):
    first = euler.frames[0]
    assert np.allclose(first[:6], [0, 0, 0, 0, 16.726, 0], atol=1e-3)
    assert first[channels.GLOVE][:6].tolist() == [77, 67, 74, 94, 165, 82]
    assert euler.labels[0] == 1 and euler.subjects[0] == 1
    glove = euler.frames[:, channels.GLOVE]
    assert glove.min() >= 0 and glove.max() <= 255 and np.array_equal(glove, np.round(glove))


def test_quaternion_file_agrees_with_euler_file(euler, quat):
    assert np.array_equal(euler.labels, quat.labels) and np.array_equal(euler.subjects, quat.subjects)
    assert np.array_equal(euler.frames[:, channels.GLOVE], quat.frames[:, channels.GLOVE])
    assert np.array_equal(euler.frames[:, channels.POSITION], quat.frames[:, channels.POSITION])
    assert _angle_diff(euler.frames[:, channels.ORIENTATION], quat.frames[:, channels.ORIENTATION]).max() < 1e-8


def test_quaternion_is_wxyz_and_euler_is_intrinsic_zyx(data_dir, euler):
    raw = _raw_quaternion_frames(data_dir)
    tracked = euler.subjects >= 3
    q = raw[tracked, 3:7]
    from_file = Rotation.from_euler("ZYX", euler.frames[tracked][:, channels.ORIENTATION], degrees=True)
    wxyz = Rotation.from_quat(q, scalar_first=True)
    assert np.degrees((wxyz.inv() * from_file).magnitude()).max() < 1e-8
    xyzw = Rotation.from_quat(q)  # the other common order does not fit
    assert np.median(np.degrees((xyzw.inv() * from_file).magnitude())) > 10.0
    extrinsic = Rotation.from_euler("zyx", euler.frames[tracked][:, channels.ORIENTATION], degrees=True)
    assert np.median(np.degrees((wxyz.inv() * extrinsic).magnitude())) > 10.0


def test_pitch_only_frames_without_tracker(data_dir, euler):
    raw = _raw_quaternion_frames(data_dir)
    no_position = np.all(euler.frames[:, channels.POSITION] == 0, axis=1)
    counts = {int(s): int(no_position[euler.subjects == s].sum()) for s in np.unique(euler.subjects)}
    assert counts == {1: 480, 2: 360, 3: 0, 4: 0, 5: 0, 6: 0, 7: 0}
    assert np.all(euler.frames[no_position, channels.YAW] == 0)
    assert np.all(euler.frames[no_position, channels.ROLL] == 0)
    pitch = np.radians(euler.frames[no_position, channels.PITCH])
    # release encoding of these rows: (w, x, y, z) = +-(sin(p/2), 0, -cos(p/2), 0), not the ZYX quaternion
    q = raw[no_position, 3:7] * np.sign(-raw[no_position, 5])[:, None]
    assert np.allclose(q[:, 0], np.sin(pitch / 2), atol=1e-9) and np.allclose(q[:, 2], -np.cos(pitch / 2), atol=1e-9)
    assert np.all(q[:, [1, 3]] == 0)


def test_position_is_in_centimetres(euler):
    tracked = euler.frames[euler.subjects >= 3][:, channels.POSITION]
    spread = np.ptp(tracked, axis=0)
    # a person's hand in front of a magnetic source: tens of cm per axis (not metres, not millimetres)
    assert np.all(spread > 20) and np.all(spread < 300)
    assert np.all(np.linalg.norm(tracked, axis=1) < 250)


def test_static_subset(euler):
    mask = euler.subjects == 3
    sub = euler.subset(mask)
    assert len(sub) == 360 and np.all(sub.subjects == 3)
    picked = euler.subset([0, 5, 7])
    assert np.array_equal(picked.frames, euler.frames[[0, 5, 7]]) and picked.source == euler.source
    with pytest.raises(IndexError):
        euler.subset(mask[:10])


# --- bad files ----------------------------------------------------------------------------

def _write(path, predictors, target, user, drop=None):
    with h5py.File(path, "w") as f:
        for name, data in (("Predictors", predictors), ("Target", target), ("User", user)):
            if name != drop:
                f.create_dataset(name, data=data)
    return path


def _good_static(n=12, rng=None):
    rng = rng or np.random.default_rng(0)
    predictors = rng.uniform(0, 200, (28, n))
    target = (np.arange(n) % 24 + 1).reshape(1, n).astype(np.int8)
    user = np.full((1, n), 3, dtype=np.int8)
    return predictors, target, user


def test_small_static_file_round_values(tmp_path):
    p, t, u = _good_static()
    ds = load_static(_write(tmp_path / "ok.h5", p, t, u))
    assert np.array_equal(ds.frames, p.T) and ds.labels.tolist() == t[0].tolist()


@pytest.mark.parametrize("case, expect", [
    ("corrupt", "not a readable HDF5"),
    ("truncated", "not a readable HDF5"),
    ("wrong_channels", "shape (27, 12)"),
    ("missing_user", "missing dataset 'User'"),
    ("nan", "NaN"),
    ("bad_label", "outside 1..24"),
    ("target_length", "'Target' has shape (1, 11)"),
    ("dynamic_file", "use load_dynamic"),
    ("missing_file", "no such file"),
])
def test_bad_static_files_name_file_and_problem(tmp_path, case, expect):
    p, t, u = _good_static()
    path = tmp_path / f"{case}.h5"
    if case == "corrupt":
        path.write_bytes(b"this is not an HDF5 file" * 50)
    elif case == "truncated":
        full = _write(tmp_path / "full.h5", p, t, u).read_bytes()
        path.write_bytes(full[: len(full) // 3])
    elif case == "wrong_channels":
        _write(path, p[:27], t, u)
    elif case == "missing_user":
        _write(path, p, t, u, drop="User")
    elif case == "nan":
        p[4, 3] = np.nan
        _write(path, p, t, u)
    elif case == "bad_label":
        t[0, 2] = 25
        _write(path, p, t, u)
    elif case == "target_length":
        _write(path, p, t[:, :11], u)
    elif case == "dynamic_file":
        _write(path, np.zeros((5, 28, 12)), t, u)
    with pytest.raises(UC2017Error) as err:
        load_static(path)
    assert str(path) in str(err.value) and expect in str(err.value)


def test_bad_dynamic_files(tmp_path):
    t = np.ones((1, 3), dtype=np.int8)
    static = _write(tmp_path / "static.h5", *_good_static())
    with pytest.raises(UC2017Error, match="static.h5.*expected \\(max_length, 28, N\\)"):
        load_dynamic(static)
    p = np.ones((10, 28, 3))
    p[:, :, 1] = 0
    with pytest.raises(UC2017Error, match="sample 1 is all zeros"):
        load_dynamic(_write(tmp_path / "empty_sample.h5", p, t, t))
    p = np.ones((10, 28, 3))
    p[2, 2, 2] = np.inf
    with pytest.raises(UC2017Error, match="inf.h5.*NaN/inf"):
        load_dynamic(_write(tmp_path / "inf.h5", p, t, t))
    with pytest.raises(UC2017Error, match="outside 1..10"):
        load_dynamic(_write(tmp_path / "label.h5", np.ones((10, 28, 3)), t * 11, t))


# --- dynamic layout -----------------------------------------------------------------------

def _dynamic_set(rng, with_zero_last_frame=False):
    samples = []
    for n in (20, 57, 224, 33):
        x = rng.uniform(-50, 200, (n, 28))
        x[:, channels.POSITION] = 0.0  # absent tracker, as for subjects 1-2
        x[:, [channels.YAW, channels.ROLL]] = 0.0
        x[n // 2, :] = 0.0  # an interior all-zero frame is data, not padding
        x[-1, 6:10] = 0.0  # the last frame has zero channels but is not all zero
        samples.append(x)
    if with_zero_last_frame:
        samples[1][-1] = 0.0
    return DynamicSet(samples, np.array([1, 4, 10, 7]), np.array([1, 2, 2, 9]), None)


@pytest.mark.parametrize("zero_last", [False, True])
def test_save_load_dynamic_round_trip(tmp_path, zero_last):
    ds = _dynamic_set(np.random.default_rng(1), zero_last)
    path = tmp_path / "dg.h5"
    save_dynamic(path, ds)
    with h5py.File(path, "r") as f:
        assert f["Predictors"].shape == (224, 28, 4) and f["Predictors"].dtype == np.float64
        assert f["Target"].shape == (1, 4) and f["Target"].dtype == np.int8
        assert f["User"].shape == (1, 4) and f["User"].dtype == np.int8
        assert ("Length" in f) == zero_last  # only needed when the padding rule cannot tell
        assert np.all(f["Predictors"][57:, :, 1] == 0)
    back = load_dynamic(path)
    assert file_kind(path) == "dynamic"
    assert back.lengths.tolist() == [20, 57, 224, 33]
    assert all(np.array_equal(a, b) for a, b in zip(ds.samples, back.samples))
    assert np.array_equal(back.labels, ds.labels) and np.array_equal(back.subjects, ds.subjects)
    assert back.synthetic is False and back.source == path


def test_padding_rule_and_padded():
    x = np.ones((6, 28))
    x[2] = 0
    padded = np.vstack([x, np.zeros((4, 28))])
    assert sample_length(padded) == 6
    ds = DynamicSet([x, x[:3]], np.array([1, 2]), np.array([1, 1]), None)
    assert ds.padded().shape == (2, 6, 28) and np.all(ds.padded()[1, 3:] == 0)
    assert len(ds.subset(np.array([False, True]))) == 1


def test_dynamic_quaternion_layout_is_converted(tmp_path):
    rng = np.random.default_rng(2)
    euler = np.column_stack([rng.uniform(10, 90, (15, 3)), rng.uniform(-170, 170, 15), rng.uniform(-80, 80, 15),
                             rng.uniform(-170, 170, 15), rng.integers(1, 255, (15, 22))])
    quat = Rotation.from_euler("ZYX", euler[:, 3:6], degrees=True).as_quat(scalar_first=True)
    q_frames = np.column_stack([euler[:, :3], quat, euler[:, 6:]])
    assert np.allclose(quaternion_frames_to_euler(q_frames), euler, atol=1e-9)
    p = np.zeros((20, 29, 1))
    p[:15, :, 0] = q_frames
    one = np.ones((1, 1), dtype=np.int8)
    back = load_dynamic(_write(tmp_path / "DG10_dataset.h5", p, one, one))
    assert back.samples[0].shape == (15, 28) and np.allclose(back.samples[0], euler, atol=1e-9)


def test_save_dynamic_rejects_bad_sets(tmp_path):
    x = np.ones((5, 28))
    with pytest.raises(UC2017Error, match="int8"):
        save_dynamic(tmp_path / "a.h5", DynamicSet([x], np.array([1]), np.array([300]), None))
    with pytest.raises(UC2017Error, match="sample 0 has shape"):
        save_dynamic(tmp_path / "b.h5", DynamicSet([x[:, :27]], np.array([1]), np.array([1]), None))
    assert not list(tmp_path.iterdir())


# --- data discovery -----------------------------------------------------------------------

def _data(directory, name=locate.STATIC_EULER_FILE):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / name).write_bytes(b"x")
    return directory


def test_find_data_dir_order(tmp_path, monkeypatch):
    repo = tmp_path / "work" / "repo"
    repo.mkdir(parents=True)
    monkeypatch.setattr(locate, "REPO_ROOT", repo)
    monkeypatch.delenv(locate.ENV_VAR, raising=False)
    monkeypatch.delenv(locate.SEARCH_ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))

    with pytest.raises(DataNotFoundError) as err:
        find_data_dir()
    for place in (repo / "shared", tmp_path / "work" / "shared", tmp_path / "cache" / "gesture_hri"):
        assert str(place) in str(err.value)

    cache = _data(tmp_path / "cache" / "gesture_hri" / "uc2017")
    assert find_data_dir() == cache
    parent_shared = _data(tmp_path / "work" / "shared" / "data" / "uc2017")
    assert find_data_dir() == parent_shared
    repo_shared = _data(repo / "shared" / "data" / "uc2017", locate.DYNAMIC_FILES[0])
    assert find_data_dir() == repo_shared
    env = _data(tmp_path / "env")
    monkeypatch.setenv(locate.ENV_VAR, str(env))
    assert find_data_dir() == env
    explicit = _data(tmp_path / "explicit", locate.STATIC_QUATERNION_FILE)
    assert find_data_dir(explicit) == explicit
    assert find_data_dir(str(explicit)) == explicit


def test_data_search_off_hides_shared_folders_and_cache_but_not_explicit_dirs(tmp_path, monkeypatch):
    repo = tmp_path / "work" / "repo"
    monkeypatch.setattr(locate, "REPO_ROOT", repo)
    monkeypatch.delenv(locate.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    for directory in (repo / "shared" / "data" / "uc2017", tmp_path / "work" / "shared" / "data" / "uc2017",
                      tmp_path / "cache" / "gesture_hri" / "uc2017"):
        _data(directory)
    monkeypatch.setenv(locate.SEARCH_ENV_VAR, "off")
    with pytest.raises(DataNotFoundError, match=r"not searched: \$GESTURE_HRI_DATA_SEARCH=off") as err:
        find_data_dir()
    assert str(tmp_path) not in str(err.value)  # none of the (data-holding) folders was tried
    from gesture_hri.data.sources import locate_data_dir

    assert locate_data_dir() is None  # compose, train and the scripts take the SYNTHETIC fallback
    explicit = _data(tmp_path / "explicit")
    assert find_data_dir(explicit) == explicit
    monkeypatch.setenv(locate.ENV_VAR, str(explicit))
    assert find_data_dir() == explicit
    monkeypatch.delenv(locate.ENV_VAR)
    monkeypatch.setenv(locate.SEARCH_ENV_VAR, "On")
    assert find_data_dir() == repo / "shared" / "data" / "uc2017"
    monkeypatch.setenv(locate.SEARCH_ENV_VAR, "nope")
    with pytest.raises(DataNotFoundError, match="must be 'on' or 'off'"):
        find_data_dir()


def test_find_data_dir_explicit_and_env_must_hold_data(tmp_path, monkeypatch):
    monkeypatch.setattr(locate, "REPO_ROOT", tmp_path / "repo")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    _data(tmp_path / "cache" / "gesture_hri" / "uc2017")
    with pytest.raises(DataNotFoundError, match="--data"):
        find_data_dir(tmp_path / "empty")
    monkeypatch.setenv(locate.ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(DataNotFoundError, match="UC2017_DIR"):
        find_data_dir()


def test_cache_dir_defaults_to_home(tmp_path, monkeypatch):
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert locate.cache_dir() == tmp_path / ".cache" / "gesture_hri" / "uc2017"


def test_file_helpers(tmp_path):
    d = _data(tmp_path / "d")
    assert static_file(d) == d / locate.STATIC_EULER_FILE
    with pytest.raises(DataNotFoundError):
        static_file(d, euler=False)
    assert dynamic_file(d) is None
    _data(d, "DG10_dataset.h5")
    assert dynamic_file(d) == d / "DG10_dataset.h5"
    _data(d, "DG10_dataset_euler.h5")
    assert dynamic_file(d) == d / "DG10_dataset_euler.h5"


def test_data_layer_imports_no_ros():
    code = ("import sys, gesture_hri.data.uc2017, gesture_hri.data.locate, gesture_hri.data.fetch, "
            "gesture_hri.data.synthetic; sys.exit(any(m.split('.')[0] in ('rclpy', 'rosidl_runtime_py') "
            "for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
