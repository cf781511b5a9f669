"""SYNTHETIC static gestures (gesture_hri.data.synthetic_static) and the UC2017-or-synthetic fallback."""
import copy
import functools
import json

import h5py
import numpy as np
import pytest
from sklearn.ensemble import RandomForestClassifier

from gesture_hri import channels
from gesture_hri.data import locate, sources
from gesture_hri.data.locate import DataNotFoundError
from gesture_hri.data.synthetic import GestureConfigError, generate_dynamic
from gesture_hri.data.synthetic_static import (
    POSE_DOFS, generate_static, glove_prototypes, glove_readings, load_static_config,
)
from gesture_hri.data.uc2017 import SG_CLASS_NAMES, load_static

SG = {name: k for k, name in enumerate(SG_CLASS_NAMES)}  # class name -> row of glove_prototypes
INDEX_SENSORS = [4, 5]  # glove g5, g6: index MCP, PIP
OTHER_FINGER_SENSORS = [7, 8, 11, 12, 15, 16]  # middle, ring, little MCP and PIP


@pytest.fixture(scope="module")
def config():
    return load_static_config()


@pytest.fixture(scope="module")
def default_set():
    return generate_static()


@pytest.fixture
def no_data(tmp_path, monkeypatch):
    """A machine without UC2017 files: no $UC2017_DIR, an empty repository root and user cache."""
    monkeypatch.setattr(locate, "REPO_ROOT", tmp_path / "repo")
    monkeypatch.delenv(locate.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    return tmp_path


def _write_static_file(path, n=48, seed=0):
    """A small SG24 euler file in the MATLAB-transposed layout."""
    rng = np.random.default_rng(seed)
    frames = np.zeros((n, channels.N_CHANNELS))
    frames[:, channels.GLOVE] = rng.integers(0, 256, (n, channels.N_GLOVE))
    frames[:, channels.PITCH] = rng.uniform(-60, 60, n)
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f.create_dataset("Predictors", data=frames.T)
        f.create_dataset("Target", data=(np.arange(n) % 24 + 1).reshape(1, -1).astype(np.int8))
        f.create_dataset("User", data=np.ones((1, n), dtype=np.int8))


# -- generator ------------------------------------------------------------------------------

def test_seeded_and_subject_k_independent_of_the_number_of_subjects():
    a = generate_static(n_subjects=2, reps_per_class=3, seed=5)
    b = generate_static(n_subjects=2, reps_per_class=3, seed=5)
    c = generate_static(n_subjects=2, reps_per_class=3, seed=6)
    wider = generate_static(n_subjects=3, reps_per_class=3, seed=5)
    assert np.array_equal(a.frames, b.frames) and np.array_equal(a.labels, b.labels)
    assert not np.array_equal(a.frames, c.frames)
    first_two = np.isin(wider.subjects, a.subjects)
    assert np.array_equal(wider.frames[first_two], a.frames) and np.array_equal(wider.labels[first_two], a.labels)


def test_layout_ranges_and_synthetic_marking(default_set, config):
    ds = default_set
    assert ds.frames.shape == (7 * 24 * 12, channels.N_CHANNELS) and ds.frames.dtype == np.float64
    assert ds.synthetic is True and ds.source is None and "SYNTHETIC" in ds.description
    assert ds.class_names == SG_CLASS_NAMES and set(np.unique(ds.labels)) == set(range(1, 25))
    glove = ds.frames[:, channels.GLOVE]
    assert np.all(glove == np.round(glove)) and glove.min() >= 0 and glove.max() <= 255
    assert glove.std(axis=0).min() > 5  # every sensor carries signal
    assert np.all(np.abs(ds.frames[:, channels.PITCH]) < 90)
    for channel in (channels.YAW, channels.ROLL):
        assert np.all((ds.frames[:, channel] >= -180) & (ds.frames[:, channel] < 180))
    for axis, channel in zip("xyz", range(3)):
        lo, hi = config["sample"]["position_cm"][axis]
        assert lo <= ds.frames[:, channel].min() and ds.frames[:, channel].max() <= hi
    pitch_of_class = np.array([ds.frames[ds.labels == k, channels.PITCH].mean() for k in range(1, 25)])
    assert np.abs(pitch_of_class - config["_orientation"][:, 0]).max() < 8.0


def test_balanced_classes_and_subject_ids_apart_from_real_and_dg_ids(default_set):
    ds = default_set
    assert list(np.unique(ds.subjects)) == list(range(201, 208))
    counts = np.array([[np.sum((ds.subjects == s) & (ds.labels == k)) for k in range(1, 25)]
                       for s in np.unique(ds.subjects)])
    assert np.all(counts == 12)
    sub = ds.subset(ds.subjects == 203)
    assert sub.synthetic and sub.description == ds.description and len(sub) == 24 * 12
    custom = generate_static(n_subjects=1, reps_per_class=1, first_subject_id=50)
    assert set(custom.subjects) == {50}


def test_prototypes_match_the_hand_shapes_the_dg_generator_uses(config):
    proto = glove_prototypes(config)
    assert proto.shape == (24, channels.N_GLOVE) and proto.min() >= 0 and proto.max() <= 255
    means = proto.mean(axis=1)
    # params/dg10_gestures.yaml: SG19 open hand (lowest mean reading), SG7 fist (highest), SG2 pointing.
    assert means.argmin() == SG["SG19"] and means.argmax() == SG["SG7"]
    point, fist, open_hand = proto[SG["SG2"]], proto[SG["SG7"]], proto[SG["SG19"]]
    assert np.all(point[INDEX_SENSORS] < fist[INDEX_SENSORS] - 60)  # index straight
    assert np.all(np.abs(point[INDEX_SENSORS] - open_hand[INDEX_SENSORS]) < 20)
    assert np.all(point[OTHER_FINGER_SENSORS] > open_hand[OTHER_FINGER_SENSORS] + 50)  # the others flexed
    # As in UC2017, some hand shapes differ only in pitch.
    for same in (("SG2", "SG16", "SG22"), ("SG3", "SG17"), ("SG4", "SG18")):
        rows = [SG[name] for name in same]
        assert np.allclose(proto[rows], proto[rows[0]])
        pitches = config["_orientation"][rows, 0]
        assert np.diff(np.sort(pitches)).min() >= 25
    others = np.delete(proto, [SG[n] for n in ("SG16", "SG17", "SG18", "SG22")], axis=0)
    distances = np.linalg.norm(others[:, None] - others[None], axis=2)
    assert distances[np.triu_indices(len(others), 1)].min() > 30  # every other class has its own shape


def test_sensor_model_is_linear_between_the_configured_readings(config):
    zeros, ones = np.zeros(len(POSE_DOFS)), np.ones(len(POSE_DOFS))
    raw = np.array([s["raw"] for s in config["glove"]["sensors"]], dtype=float)
    assert np.allclose(glove_readings(zeros, config), raw[:, 0])
    assert np.allclose(glove_readings(ones, config), raw[:, 1])
    assert np.allclose(glove_readings(0.5 * ones, config), raw.mean(axis=1))


@pytest.mark.parametrize("edit, message", [
    (lambda c: c["classes"].pop("SG13"), "classes: missing SG13"),
    (lambda c: c["classes"]["SG5"].pop("pitch_deg"), "classes.SG5: missing field 'pitch_deg'"),
    (lambda c: c["classes"]["SG4"].update(index=1.5), "classes.SG4.index[0]: 1.5 is outside [0, 1]"),
    (lambda c: c["classes"]["SG4"].update(spread=[0.1, 0.2]), "classes.SG4.spread: expected one number or a list of 3"),
    (lambda c: c["glove"]["sensors"][3].update(dof="elbow"), "glove.sensors[3]: 'dof' must be one of"),
    (lambda c: c["glove"]["sensors"].pop(), "glove.sensors: expected 22 entries"),
    (lambda c: c.pop("noise"), "missing section 'noise'"),
    (lambda c: c["glove"]["sensors"][0].update(raw=[10, "x"]), r"glove.sensors[0].raw: expected [low, high]"),
    (lambda c: c["sample"]["position_cm"].pop("z"), "sample.position_cm.z: expected [low, high]"),
])
def test_bad_definitions_name_the_field(config, edit, message):
    plain = copy.deepcopy({k: v for k, v in config.items() if not k.startswith("_")})
    edit(plain)
    with pytest.raises(GestureConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        generate_static(n_subjects=1, reps_per_class=1, config=plain)


def test_a_classifier_is_far_above_chance_but_not_perfect_across_subjects(default_set):
    ds = default_set
    train, test = ds.subjects <= 205, ds.subjects > 205
    features = list(range(6, 28)) + [channels.PITCH]
    scores = {}
    for name, cols in (("glove+pitch", features), ("glove", features[:-1])):
        rf = RandomForestClassifier(n_estimators=100, random_state=0).fit(ds.frames[train][:, cols], ds.labels[train])
        scores[name] = float(np.mean(rf.predict(ds.frames[test][:, cols]) == ds.labels[test]))
    assert 0.6 < scores["glove+pitch"] < 0.98, scores  # chance is 1/24
    assert scores["glove"] < scores["glove+pitch"] - 0.1, scores  # pitch separates same-shape classes


def test_dg_generator_takes_its_hand_shapes_from_the_synthetic_static_set(default_set):
    dg = generate_dynamic(n_subjects=2, reps_per_class=2, seed=0, static_set=default_set)
    assert dg.synthetic and set(dg.subjects) == {101, 102} and len(dg) == 40
    dg1 = dg.samples[int(np.flatnonzero(dg.labels == 1)[0])]  # open hand throughout
    open_mean = default_set.frames[default_set.labels == SG["SG19"] + 1][:, channels.GLOVE].mean()
    assert abs(dg1[:, channels.GLOVE].mean() - open_mean) < 25


# -- fallback -------------------------------------------------------------------------------

def test_fallback_to_synthetic_without_uc2017_files(no_data):
    messages = []
    ds = sources.static_data(log=messages.append)
    assert ds.synthetic and len(ds) == 7 * 24 * 12
    assert len(messages) == 1 and "UC2017 static files not found" in messages[0]
    assert "using SYNTHETIC static gestures" in messages[0] and str(no_data / "cache") in messages[0]
    assert sources.locate_data_dir() is None and sources.real_static_file() is None
    assert sources.default_models_dir() == sources.SYNTHETIC_MODELS_DIR
    with pytest.raises(DataNotFoundError, match="UC2017 static files not found"):
        sources.static_data(allow_synthetic=False)


def test_fallback_logs_a_warning_by_default(no_data, caplog):
    with caplog.at_level("WARNING", logger="gesture_hri.data.sources"):
        assert sources.static_data().synthetic
    assert "SYNTHETIC" in caplog.text


def test_explicit_directories_without_files_stay_errors(no_data, monkeypatch):
    empty = no_data / "empty"
    empty.mkdir()
    with pytest.raises(DataNotFoundError, match="from --data"):
        sources.static_data(empty)
    dg_only = no_data / "dg_only"
    dg_only.mkdir()
    (dg_only / locate.DYNAMIC_FILES[0]).write_bytes(b"")
    with pytest.raises(DataNotFoundError, match="holds no SG24_dataset_euler.h5"):
        sources.static_data(dg_only)
    monkeypatch.setenv(locate.ENV_VAR, str(empty))
    with pytest.raises(DataNotFoundError, match="UC2017_DIR"):
        sources.static_data()
    with pytest.raises(DataNotFoundError):
        sources.default_models_dir()


def test_real_files_win_when_present(no_data):
    _write_static_file(no_data / "cache" / "gesture_hri" / "uc2017" / locate.STATIC_EULER_FILE)
    messages = []
    ds = sources.static_data(log=messages.append)
    assert not ds.synthetic and len(ds) == 48 and not messages
    assert sources.default_models_dir() == sources.REAL_MODELS_DIR


def test_discovered_directory_without_the_static_file_falls_back(no_data):
    cache = no_data / "cache" / "gesture_hri" / "uc2017"
    cache.mkdir(parents=True)
    (cache / locate.DYNAMIC_FILES[0]).write_bytes(b"")
    assert sources.locate_data_dir() == cache
    assert sources.static_data(log=lambda m: None).synthetic


def test_uc2017_static_set_is_not_marked_synthetic(uc2017_dir):
    ds = load_static(locate.static_file(uc2017_dir))
    assert ds.synthetic is False and ds.description == "" and ds.subset([0, 1]).synthetic is False


# -- callers --------------------------------------------------------------------------------

SMALL_SCENARIO = {
    "name": "small", "subjects": [3, 4], "seed": 1,
    "sequence": [{"idle": 0.5}, {"static": "SG7", "hold_s": 0.5}, {"dynamic": "DG1"},
                 {"static": "SG2", "hold_s": 0.5, "subject": 4}, {"idle": 0.5}],
}


def test_compose_without_real_data_uses_synthetic_subjects(no_data):
    from gesture_hri.stream.compose import compose

    stream = compose(SMALL_SCENARIO)
    assert [e.label for e in stream.events] == ["SG7", "DG1", "SG2"]
    assert stream.events[2].subject == 202  # scenario subject 4 is played by the second synthetic subject
    assert {e.subject for e in stream.events} <= {201, 202}
    assert "SYNTHETIC static" in stream.dynamic_source
    with pytest.raises(DataNotFoundError):
        compose(SMALL_SCENARIO, no_data / "nowhere")


@pytest.mark.timeout(120)
def test_train_cli_on_synthetic_data_writes_models_marked_synthetic(no_data, monkeypatch, capsys):
    from gesture_hri.cli.main import main
    from gesture_hri.recognition import training
    from gesture_hri.recognition.persistence import read_metadata

    # Small sets keep this test fast; the wiring is what is tested.
    monkeypatch.setattr(sources, "generate_static",
                        functools.partial(generate_static, n_subjects=2, reps_per_class=5))
    monkeypatch.setattr(training, "synthetic_dynamic_training_set",
                        functools.partial(generate_dynamic, n_subjects=2, reps_per_class=4))
    monkeypatch.chdir(no_data)
    assert main(["train", "--online-model", "rocket", "--no-progress", "--no-segmented"]) == 0
    out = capsys.readouterr().out
    assert "models written to models-synthetic" in out and "(SYNTHETIC data)" in out
    models = no_data / sources.SYNTHETIC_MODELS_DIR
    assert (models / "deployed.json").is_file() and not (no_data / "models").exists()
    for role in json.loads((models / "deployed.json").read_text()):
        meta = read_metadata(models / role)
        assert meta["synthetic"] is True, role
    assert "synthetic_static" in read_metadata(models / "sg")["description"]

    empty = no_data / "empty"
    empty.mkdir()
    assert main(["train", "--data", str(empty), "--out", str(no_data / "m2"), "--no-progress"]) == 2
    assert "holds no UC2017 file" in capsys.readouterr().err and not (no_data / "m2").exists()
