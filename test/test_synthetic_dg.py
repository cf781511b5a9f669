"""SYNTHETIC DG10 generator: definitions, determinism, layout round trip, and the properties the paper describes."""
import copy

import h5py
import numpy as np
import pytest
from scipy.interpolate import interp1d
from scipy.spatial.transform import Rotation
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from gesture_hri import channels
from gesture_hri.cli.main import main as cli_main
from gesture_hri.data.synthetic import (
    GestureConfigError, default_config_path, generate_dynamic, load_gesture_config, minimum_jerk,
)
from gesture_hri.data.uc2017 import load_dynamic, save_dynamic


@pytest.fixture(scope="module")
def config():
    return load_gesture_config()


@pytest.fixture(scope="module")
def full(static_set, config):
    return generate_dynamic(seed=0, config=config, static_set=static_set)


def _local(x):
    """The paper's transform: positions relative to the first frame, rotated by minus its yaw."""
    r0 = Rotation.from_euler("z", x[0, channels.YAW], degrees=True).as_matrix()
    return (x[:, channels.POSITION] - x[0, channels.POSITION]) @ r0


def test_config_defines_ten_gestures(config):
    assert default_config_path().name == "dg10_gestures.yaml"
    gestures = config["gestures"]
    assert [f"DG{k}" for k in range(1, 11)] == list(gestures)
    open_hand = {gestures[f"DG{k}"]["hand"]["start"] for k in range(1, 7)}
    assert len(open_hand) == 1 and all(gestures[f"DG{k}"]["hand"]["end"] in open_hand for k in range(1, 7))
    assert all(gestures[f"DG{k}"]["hand"]["start"] != gestures[f"DG{k}"]["hand"]["end"] for k in range(7, 11))


def test_bad_config_is_reported(config, tmp_path):
    broken = copy.deepcopy(config)
    del broken["gestures"]["DG4"]
    with pytest.raises(GestureConfigError, match="missing DG4"):
        generate_dynamic(config=broken)
    broken = copy.deepcopy(config)
    broken["gestures"]["DG7"]["hand"]["end"] = "SG31"
    with pytest.raises(GestureConfigError, match="gestures.DG7.hand.end"):
        generate_dynamic(config=broken)
    bad = tmp_path / "bad.yaml"
    bad.write_text("gestures: [unclosed")
    with pytest.raises(GestureConfigError, match="bad.yaml"):
        load_gesture_config(bad)


def test_minimum_jerk_profile():
    tau = np.linspace(0, 1, 101)
    s = minimum_jerk(tau)
    assert s[0] == 0 and s[-1] == 1 and np.isclose(s[50], 0.5) and np.all(np.diff(s) >= 0)
    assert np.isclose(np.gradient(s, tau)[0], 0, atol=1e-3)


def test_default_set_shape_and_labels(full):
    assert len(full) == 1320 and full.synthetic and "SYNTHETIC" in full.description
    assert np.all(np.bincount(full.labels)[1:] == 132)
    assert np.unique(full.subjects).tolist() == [101, 102, 103, 104, 105, 106]
    assert full.lengths.min() >= 20 and full.lengths.max() <= 224
    assert np.ptp(full.lengths) > 120  # durations vary widely, like the release's 20-224 frames
    frames = np.vstack(full.samples)
    assert np.all(np.isfinite(frames)) and not np.any(np.all(frames == 0, axis=1))
    glove = frames[:, channels.GLOVE]
    assert glove.min() >= 0 and glove.max() <= 255 and np.array_equal(glove, np.round(glove))
    assert np.all(np.abs(frames[:, channels.PITCH]) < 90) and np.all(np.abs(frames[:, [3, 5]]) <= 180)


def test_seeded_and_deterministic(static_set, config):
    a = generate_dynamic(2, 2, seed=5, config=config, static_set=static_set)
    b = generate_dynamic(2, 2, seed=5, config=config, static_set=static_set)
    c = generate_dynamic(2, 2, seed=6, config=config, static_set=static_set)
    more = generate_dynamic(3, 2, seed=5, config=config, static_set=static_set)
    assert all(np.array_equal(x, y) for x, y in zip(a.samples, b.samples)) and np.array_equal(a.labels, b.labels)
    assert not np.array_equal(a.samples[0], c.samples[0])
    assert all(np.array_equal(x, y) for x, y in zip(a.samples, more.samples[: len(a)]))  # subject k fixed by seed
    with pytest.raises(ValueError, match="int8"):
        generate_dynamic(30, 1, config=config, static_set=static_set)


def test_file_round_trip_keeps_release_layout(static_set, config, tmp_path):
    ds = generate_dynamic(2, 3, seed=1, config=config, static_set=static_set)
    path = tmp_path / "DG10_synthetic.h5"
    save_dynamic(path, ds)
    with h5py.File(path, "r") as f:
        assert set(f) == {"Predictors", "Target", "User"}  # lengths recoverable from the padding alone
        assert f["Predictors"].shape == (ds.lengths.max(), 28, len(ds))
        assert f["Target"].dtype == np.int8 and f["User"].shape == (1, len(ds))
        assert int(f.attrs["synthetic"]) == 1 and "SYNTHETIC" in f.attrs["description"]
    back = load_dynamic(path)
    assert back.synthetic and back.description == ds.description
    assert all(np.array_equal(x, y) for x, y in zip(ds.samples, back.samples))
    assert np.array_equal(back.labels, ds.labels) and np.array_equal(back.subjects, ds.subjects)


def test_second_half_of_dg1_moves_like_first_half_of_dg2(full):
    def halves(label):
        first, second = [], []
        for x in full.subset(full.labels == label).samples:
            p = _local(x)
            mid = len(p) // 2
            first.append(p[mid] - p[0])
            second.append(p[-1] - p[mid])
        return np.mean(first, axis=0), np.mean(second, axis=0)

    def cos(a, b):
        return a @ b / np.linalg.norm(a) / np.linalg.norm(b)

    dg1_first, dg1_second = halves(1)
    dg2_first, _ = halves(2)
    assert cos(dg1_second, dg2_first) > 0.9
    assert cos(dg1_first, dg2_first) < -0.9
    assert dg1_first[1] < -5 and dg2_first[1] > 5  # DG1 moves right (-y in {L}), DG2 left


def test_motion_lives_in_the_users_frame(full):
    dg3 = full.subset(full.labels == 3)  # push forward and back
    world, local = [], []
    for x in dg3.samples:
        peak = np.argmax(np.linalg.norm(x[:, :3] - x[0, :3], axis=1))
        world.append(x[peak, :3] - x[0, :3])
        local.append(_local(x)[peak])
    world_dirs = np.arctan2(np.array(world)[:, 1], np.array(world)[:, 0])
    local_dirs = np.arctan2(np.array(local)[:, 1], np.array(local)[:, 0])
    # headings are random: in the world frame the direction is spread, in {L} it points forward
    assert np.abs(np.mean(np.exp(1j * world_dirs))) < 0.3
    assert np.abs(np.mean(np.exp(1j * local_dirs))) > 0.8 and np.median(np.array(local)[:, 0]) > 5


def test_hand_shape_changes_only_for_dg7_to_dg10(full, static_set, config):
    change = np.array([np.abs(x[-1, channels.GLOVE] - x[0, channels.GLOVE]).mean() for x in full.samples])
    for k in range(1, 7):
        assert np.median(change[full.labels == k]) < 15
    for k in range(7, 11):
        assert np.median(change[full.labels == k]) > 20
    fist = int(config["gestures"]["DG7"]["hand"]["end"][2:])
    fist_mean = static_set.frames[static_set.labels == fist][:, channels.GLOVE].mean(axis=0)
    ends = np.array([x[-1, channels.GLOVE] for x in full.subset(full.labels == 7).samples])
    starts = np.array([x[0, channels.GLOVE] for x in full.subset(full.labels == 7).samples])
    assert np.linalg.norm(ends.mean(0) - fist_mean) < np.linalg.norm(starts.mean(0) - fist_mean) / 2


def test_needs_the_local_transform_and_is_not_trivial(static_set, config):
    ds = generate_dynamic(4, 8, seed=3, config=config, static_set=static_set)

    def features(x, local):
        x = x.copy()
        if local:
            x[:, channels.POSITION] = _local(x)
            x[:, channels.YAW] = np.degrees(np.unwrap(np.radians(x[:, channels.YAW]))) - x[0, channels.YAW]
        s = np.linspace(0, 1, len(x))
        return interp1d(s, x, axis=0)(np.linspace(0, 1, 20)).ravel()

    scores = {}
    for local in (False, True):
        X = np.array([features(x, local) for x in ds.samples])
        accs = []
        for s in np.unique(ds.subjects):
            train, test = ds.subjects != s, ds.subjects == s
            clf = make_pipeline(StandardScaler(), KNeighborsClassifier(3)).fit(X[train], ds.labels[train])
            accs.append(clf.score(X[test], ds.labels[test]))
        scores[local] = np.mean(accs)
    assert scores[True] > scores[False] + 0.1
    assert 0.3 < scores[True] < 0.95  # leave-one-subject-out with a plain k-NN: far from perfect


def test_cli_generate_and_info(static_set, tmp_path, capsys):
    out = tmp_path / "dg.h5"
    assert cli_main(["data", "generate", "--out", str(out), "--subjects", "1", "--reps", "2", "--seed", "4"]) == 0
    ds = load_dynamic(out)
    assert len(ds) == 20 and ds.synthetic and np.all(ds.subjects == 101)
    assert cli_main(["data", "info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "SYNTHETIC" in text and "samples: 20" in text and "101: 20" in text
    assert cli_main(["data", "info", str(tmp_path / "missing.h5")]) == 1
    capsys.readouterr()


def test_cli_generate_replaces_only_its_own_file(static_set, tmp_path, capsys):
    """An existing --out is refused; --overwrite replaces a synthetic DG10 file, never another file."""
    out, notes = tmp_path / "dg.h5", tmp_path / "notes.txt"
    args = ["--subjects", "1", "--reps", "1", "--seed", "4"]
    assert cli_main(["data", "generate", "--out", str(out), *args]) == 0
    before = out.read_bytes()
    assert cli_main(["data", "generate", "--out", str(out), *args, "--seed", "5"]) == 1
    assert "exists already" in capsys.readouterr().err and out.read_bytes() == before
    assert cli_main(["data", "generate", "--out", str(out), *args, "--seed", "5", "--overwrite"]) == 0
    assert out.read_bytes() != before and load_dynamic(out).synthetic
    notes.write_text("mine")
    assert cli_main(["data", "generate", "--out", str(notes), *args, "--overwrite"]) == 1
    assert "not a synthetic DG10 file" in capsys.readouterr().err and notes.read_text() == "mine"
