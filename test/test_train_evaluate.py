"""Training CLI, deployed runtime API, `evaluate --json`, protocol splits and the threshold trade-off."""
import json

import numpy as np
import pytest

from gesture_hri.cli.main import main
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.uc2017 import save_dynamic
from gesture_hri.recognition import training
from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.recognition.evaluation import prefix_lengths, threshold_tradeoff
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.persistence import ModelFormatError
from gesture_hri.recognition.protocol import loso_folds, paper_split
from gesture_hri.recognition.static_models import StaticGestureClassifier


@pytest.fixture(scope="module")
def data_dir():
    """The UC2017 directory, or None: train then falls back to the SYNTHETIC static set."""
    from gesture_hri.data.sources import locate_data_dir
    return locate_data_dir()


def _tiny(role, seed=0, online="rocket"):
    if role == "sg":
        return StaticGestureClassifier("rf", seed)
    if role == "dg_full":
        return FullGestureClassifier("ci", "lda", seed=seed)
    return RocketOnlineClassifier(kernels_per_dilation=4, n_biases=2, prefix_stride=10, seed=seed)


@pytest.fixture(scope="module")
def models_dir(data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    mp = pytest.MonkeyPatch()
    mp.setattr(training, "make_deployable", _tiny)
    mp.setattr(training, "synthetic_dynamic_training_set",
               lambda seed, static_set: generate_dynamic(n_subjects=2, reps_per_class=4, seed=seed,
                                                         static_set=static_set))
    try:
        import io
        from contextlib import redirect_stdout
        buf = io.StringIO()
        with redirect_stdout(buf):
            data = ["--data", str(data_dir)] if data_dir is not None else []
            assert main(["train", *data, "--out", str(out), "--no-progress", "--no-segmented"]) == 0
    finally:
        mp.undo()
    return out, buf.getvalue()


def test_train_writes_models_with_metadata(models_dir, static_set):
    out, stdout = models_dir
    if "SYNTHETIC" not in stdout:
        pytest.skip("a real DG10 file was found: synthetic path not exercised")
    for role in training.ROLES:
        meta = json.loads((out / role / "model.json").read_text())
        assert meta["role"] == role and len(meta["data_hash"]) == 64
        assert "holdout_accuracy" in meta["metrics"]
        assert meta["synthetic"] == (static_set.synthetic or role != "sg")
    assert json.loads((out / "dg_full" / "model.json").read_text())["class_names"][0] == "DG1"


def test_load_deployed_runtime_api(models_dir, static_set):
    dep = load_deployed(models_dir[0])
    proba = dep.classify_static(static_set.frames[0])
    assert proba.shape == (24,) and abs(proba.sum() - 1) < 1e-9
    assert dep.static_class_names[0] == "SG1" and len(dep.dynamic_class_names) == 10
    sample = generate_dynamic(n_subjects=1, reps_per_class=1, seed=5, static_set=static_set).samples[0]
    state = dep.dynamic_start()
    for frame in sample:
        p = dep.dynamic_step(state, frame)
    np.testing.assert_allclose(p, dep.dg_online.predict_proba_prefix(sample, len(sample)), atol=1e-9)
    assert dep.classify_full(sample).shape == (10,)
    before = (dep.classify_static(static_set.frames[0]), dep.classify_full(sample, (0, 15)))
    dep.warm_up((0, 15))  # one call of each model, nothing kept
    np.testing.assert_array_equal(dep.classify_static(static_set.frames[0]), before[0])
    np.testing.assert_array_equal(dep.classify_full(sample, (0, 15)), before[1])
    load_deployed(models_dir[0], ("sg",)).warm_up()  # a role that is not loaded is skipped


def test_each_classifier_node_loads_only_its_roles_and_the_static_one_stays_without_torch(models_dir):
    import subprocess
    import sys

    from gesture_hri.recognition.deployed import DYNAMIC_ROLES, STATIC_ROLES

    dynamic = load_deployed(models_dir[0], DYNAMIC_ROLES)
    assert dynamic.sg is None and dynamic.static_class_names == () and len(dynamic.dynamic_class_names) == 10
    # the SG classifier's process (what its node loads) never imports torch: seconds of start-up and
    # hundreds of MB per process
    code = ("import sys; from gesture_hri.recognition.deployed import load_deployed, STATIC_ROLES; "
            "m = load_deployed(sys.argv[1], STATIC_ROLES); m.warm_up(); "
            "print(type(m.sg).__name__, m.dg_online is None, 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code, str(models_dir[0])], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["StaticGestureClassifier", "True", "False"], out.stdout + out.stderr
    assert STATIC_ROLES + DYNAMIC_ROLES == ("sg", "dg_online", "dg_full")
    with pytest.raises(ValueError, match="expected some of"):
        load_deployed(models_dir[0], ("sg", "dg"))


def test_load_deployed_missing_index_is_clear(tmp_path):
    with pytest.raises(ModelFormatError, match="gesture-hri train"):
        load_deployed(tmp_path)


def test_evaluate_json_on_static_file(models_dir, uc2017_dir, capsys):
    """Scores on the real SG24 file (2280 samples of subjects 1-7): needs UC2017."""
    from gesture_hri.data.locate import static_file
    assert main(["evaluate", "--models", str(models_dir[0]), "--data", str(static_file(uc2017_dir)), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    rep = result["models"]["sg"]
    assert result["layout"] == "static" and rep["n_samples"] == 2280
    assert rep["accuracy"] > 0.9 and set(rep["per_subject"]) == {str(s) for s in range(1, 8)}
    assert len(rep["per_class"]) == 24


def test_evaluate_json_on_generated_dynamic_file(models_dir, static_set, tmp_path, capsys):
    ds = generate_dynamic(n_subjects=1, reps_per_class=2, seed=9, static_set=static_set)
    path = tmp_path / "DG10_dataset_euler.h5"
    save_dynamic(path, ds)
    assert main(["evaluate", "--models", str(models_dir[0]), "--data", str(path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["layout"] == "dynamic" and result["synthetic"] is True
    assert set(result["models"]) == {"dg_online", "dg_full"}
    assert set(result["models"]["dg_online"]["accuracy_at_completion"]) == {"0.25", "0.5", "0.75", "1.0"}
    assert result["models"]["dg_full"]["n_samples"] == 20
    import shutil  # the models deployed.json names are the ones scored, wherever they lie

    moved = tmp_path / "moved"
    shutil.copytree(models_dir[0], moved)
    (moved / "dg_full").rename(moved / "dg_full_v2")
    index = json.loads((moved / "deployed.json").read_text())
    (moved / "deployed.json").write_text(json.dumps({**index, "dg_full": "dg_full_v2"}))
    assert main(["evaluate", "--models", str(moved), "--data", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["models"]["dg_full"]["n_samples"] == 20


def test_evaluate_bad_file_is_clear(models_dir, tmp_path, capsys):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"garbage")
    assert main(["evaluate", "--models", str(models_dir[0]), "--data", str(bad), "--json"]) == 1
    assert "bad.h5" in capsys.readouterr().err


def test_paper_split_is_stratified_and_holds_out_one_subject():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(1, 5), 60)
    subjects = rng.integers(1, 5, len(labels))
    split = paper_split(labels, subjects, seed=3)
    assert split.other_subject == 4 and np.all(subjects[split.other] == 4)
    parts = [split.train, split.val, split.test]
    assert sum(len(p) for p in parts) + len(split.other) == len(labels)
    assert len(np.intersect1d(split.train, split.test)) == 0 and not np.any(subjects[split.train] == 4)
    n_trained = np.sum(subjects != 4)
    assert abs(len(split.train) / n_trained - 0.70) < 0.02
    expected = 0.15 * np.bincount(labels[subjects != 4])[1:]
    assert np.all(np.abs(np.bincount(labels[split.test])[1:] - expected) <= 1.5)
    assert [s for s, _, _ in loso_folds(subjects)] == [1, 2, 3, 4]


def test_threshold_tradeoff_counts():
    scores = np.array([0.9, 0.8, 0.4, 0.3, 0.95])
    correct = np.array([True, True, False, True, False])
    th, fnr, tnr = threshold_tradeoff(scores, correct, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(fnr, [0.0, 1 / 3, 1.0])
    np.testing.assert_allclose(tnr, [0.0, 0.5, 1.0])


def test_prefix_lengths_ceil():
    assert prefix_lengths(10) == [3, 5, 8, 10]
    assert prefix_lengths(20) == [5, 10, 15, 20]
