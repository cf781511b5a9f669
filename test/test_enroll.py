"""`gesture-hri enroll --data`: adaptation from labelled user files, the enrolled directory, bad input."""
import hashlib
import json
import os
import shutil

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # noqa: E402 (before torch loads: see enroll_cmd)

import joblib  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from enroll_fixtures import (EXCLUDED_STATIC, TRAIN_STATIC, make_base, make_data_dir, user_sets,  # noqa: E402
                             write_user_files)

from gesture_hri.cli.main import main  # noqa: E402
from gesture_hri.data.locate import STATIC_EULER_FILE  # noqa: E402
from gesture_hri.recognition.deployed import load_deployed  # noqa: E402
from gesture_hri.recognition.enrollment import (ENROLLMENT_FILE, EnrollmentError, EnrollmentParams,  # noqa: E402
                                               UserSamples, enroll, load_user_data)
from gesture_hri.recognition.motion_frame import scaler_of, set_user_rotation  # noqa: E402
from gesture_hri.recognition.training import training_sets  # noqa: E402


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(data dir, base models, user SG + DG samples) shared by the tests of this module."""
    root = tmp_path_factory.mktemp("enroll")
    data_dir = make_data_dir(root / "data")
    base = make_base(root / "base", data_dir)
    return data_dir, base, *user_sets(per_class=2)


def digests(directory):
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def test_sg_only_adapts_sg_and_keeps_dg_models_byte_identical(setup, tmp_path, capsys):
    _, base, static, _ = setup
    user_dir = write_user_files(tmp_path / "user", static, None)
    out = tmp_path / "enrolled"
    assert main(["enroll", "--models", str(base), "--data", str(user_dir / STATIC_EULER_FILE), "--out", str(out)]) == 0
    assert "sg         adapted" in capsys.readouterr().out
    for role in ("dg_online", "dg_full"):
        assert digests(out / role) == digests(base / role)
    assert digests(out / "sg") != digests(base / "sg")
    models = load_deployed(out)
    record = json.loads((out / ENROLLMENT_FILE).read_text())
    assert record["adapted"] == ["sg"] and record["kept"] == ["dg_online", "dg_full"]
    assert record["base"] == str(base.resolve())
    assert record["user_data_hash"] == UserSamples(static).hash()
    assert models.metadata["sg"]["enrollment"]["base"] == str(base.resolve())
    assert models.metadata["sg"]["enrollment"]["user_data_hash"] == record["user_data_hash"]
    assert models.sg.user_calibration and models.sg.calibration_ is not None
    # forgetting is measured on the training subjects' hold-out, a drop of more than 1 point is a warning, and it
    # stays small (these small synthetic sets have 44 hold-out samples: one is 2.3 points)
    acc = record["holdout_accuracy_training_subjects"]["sg"]
    assert acc["base"] - acc["enrolled"] <= 0.05
    dropped = acc["base"] - acc["enrolled"] > 0.01
    assert [w.startswith("sg: accuracy on the training subjects' hold-out dropped") for w in record["warnings"]] == (
        [True] if dropped else [])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary directory left


def test_a_base_sg_model_from_before_feature_sets_keeps_the_papers_features(setup, tmp_path):
    _, base, static, _ = setup
    old = tmp_path / "old_base"
    shutil.copytree(base, old)
    meta_path = old / "sg" / "model.json"
    meta = json.loads(meta_path.read_text())
    del meta["params"]["features"]  # as written before the option existed: built on glove + pitch
    meta["feature_config"]["features"] = "glove22+pitch"
    meta_path.write_text(json.dumps(meta))
    model = joblib.load(old / "sg" / "model.joblib")
    refit = type(model)(**{**model.get_params(), "features": "glove22+pitch"}).fit(static.frames, static.labels)
    del refit.__dict__["features"], refit.features_.__dict__["features"]
    joblib.dump(refit, old / "sg" / "model.joblib")
    out = tmp_path / "enrolled"
    assert main(["enroll", "--models", str(old), "--data", str(write_user_files(tmp_path / "user", static, None)
                                                                 / STATIC_EULER_FILE), "--out", str(out)]) == 0
    enrolled = load_deployed(out)
    assert enrolled.sg.features == "glove22+pitch" and enrolled.metadata["sg"]["feature_config"]["features"] == \
        "glove22+pitch"


def test_sg_and_dg_adapt_every_role_and_fit_the_user_better(setup, tmp_path):
    _, base, static, dynamic = setup
    user = UserSamples(static, dynamic, "test user")
    record = enroll(base, user, tmp_path / "enrolled", log=lambda *_: None)
    assert record["adapted"] == ["sg", "dg_online", "dg_full"]
    base_models, enrolled = load_deployed(base), load_deployed(tmp_path / "enrolled")
    for models in (base_models, enrolled):
        models.dg_online.start()  # online models load with a working stepper
    # the user's own samples: the enrolled models fit them at least as well as the base models
    own = [np.mean(m.sg.predict(static.frames) == static.labels) for m in (base_models, enrolled)]
    own_dg = [np.mean(m.dg_full.predict(dynamic.samples) == dynamic.labels) for m in (base_models, enrolled)]
    assert own[1] >= own[0] and own[1] == 1.0
    assert own_dg[1] >= own_dg[0]
    assert enrolled.metadata["dg_online"]["enrollment"]["user_data_hash"] == user.hash()
    # the user's motion frame: recorded, and carried by both enrolled DG models (not by the base's)
    frame = record["dg_motion_frame"]
    assert set(frame) - {"reason"} == {"used", "rotation_deg", "rms_cm_without", "rms_cm", "matrix"}
    assert 0.0 <= frame["rotation_deg"] <= 180.0 and frame["rms_cm"] <= frame["rms_cm_without"]
    assert ("reason" in frame) == (not frame["used"])
    for role in ("dg_online", "dg_full"):
        carried = scaler_of(getattr(enrolled, role)).rotation_
        if frame["used"]:
            assert carried is not None and np.allclose(carried, frame["matrix"], atol=1e-6)
        else:
            assert carried is None
        assert scaler_of(getattr(base_models, role)).rotation_ is None
    without = enroll(base, user, tmp_path / "plain", EnrollmentParams(dg_motion_frame=False), log=lambda *_: None)
    assert "dg_motion_frame" not in without and scaler_of(load_deployed(tmp_path / "plain").dg_full).rotation_ is None
    # the enrolled full-gesture model blends its refit with the base model, which takes the user's motion frame too
    full = enrolled.dg_full
    assert full.prior_weight == EnrollmentParams().dg_full_prior_weight > 0
    rotation, prior_rotation = scaler_of(full).rotation_, full.prior_.named_steps["channelscaler"].rotation_
    assert (rotation is None and prior_rotation is None) or np.array_equal(rotation, prior_rotation)
    set_user_rotation(base_models.dg_full, scaler_of(full).rotation_)
    np.testing.assert_allclose(full.prior_.predict_proba(dynamic.samples[:3]),
                               base_models.dg_full.pipeline_.predict_proba(dynamic.samples[:3]), atol=1e-12)
    # enrolling an enrolled base blends with the population model, not with the previous user's refit
    again = enroll(tmp_path / "enrolled", user, tmp_path / "again", log=lambda *_: None)
    assert again["adapted"] == ["sg", "dg_online", "dg_full"]
    prior = load_deployed(tmp_path / "again").dg_full.prior_
    np.testing.assert_array_equal(*(m.named_steps["standardscaler"].mean_ for m in (prior, base_models.dg_full.pipeline_)))
    unblended = enroll(base, user, tmp_path / "unblended", EnrollmentParams(dg_full_prior_weight=0.0),
                       log=lambda *_: None)
    assert unblended["adapted"][-1] == "dg_full" and load_deployed(tmp_path / "unblended").dg_full.prior_ is None


def test_user_data_directory_with_both_files_is_read(setup, tmp_path):
    _, _, static, dynamic = setup
    user = load_user_data(write_user_files(tmp_path / "user", static, dynamic))
    assert len(user.static) == 48 and len(user.dynamic) == 20


def test_missing_classes_are_refused_and_nothing_is_written(setup, tmp_path, capsys):
    _, base, static, _ = setup
    partial = static.subset(static.labels != 24)
    user_dir = write_user_files(tmp_path / "user", partial, None)
    out = tmp_path / "enrolled"
    assert main(["enroll", "--models", str(base), "--data", str(user_dir), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "['SG24']" in err and "fewer than 1 sample" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["user"]


def test_wrong_labels_are_refused(setup, tmp_path):
    _, base, static, _ = setup
    shuffled = type(static)(static.frames, np.roll(static.labels, 7), static.subjects, None)
    with pytest.raises(EnrollmentError, match="their given label among .* wrong labels"):
        enroll(base, UserSamples(shuffled, None, "shuffled"), tmp_path / "enrolled", log=lambda *_: None)
    assert not (tmp_path / "enrolled").exists()


def test_labels_outside_the_classes_are_refused(setup, tmp_path, capsys):
    _, base, static, _ = setup
    user_dir = write_user_files(tmp_path / "user", static, None)
    import h5py

    with h5py.File(user_dir / STATIC_EULER_FILE, "r+") as f:
        f["Target"][0, 0] = 30
    assert main(["enroll", "--models", str(base), "--data", str(user_dir), "--out", str(tmp_path / "o")]) == 2
    assert "labels outside 1..24" in capsys.readouterr().err


def test_invalid_base_and_existing_out_dir_are_refused(setup, tmp_path, capsys):
    _, base, static, _ = setup
    user = UserSamples(static, None, "user")
    with pytest.raises(EnrollmentError, match="not a models directory"):
        enroll(tmp_path, user, tmp_path / "out")
    other = tmp_path / "not_ours"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    with pytest.raises(EnrollmentError, match="exists; pass --overwrite"):
        enroll(base, user, other)
    with pytest.raises(EnrollmentError, match="not an enrolled models directory"):
        enroll(base, user, other, overwrite=True)
    assert (other / "keep.txt").read_text() == "mine"
    with pytest.raises(EnrollmentError, match="replace the base models"):
        enroll(base, user, base, overwrite=True)
    out = tmp_path / "enrolled"
    enroll(base, user, out, log=lambda *_: None)
    first = json.loads((out / ENROLLMENT_FILE).read_text())
    enroll(base, UserSamples(static.subset(np.arange(len(static))[::-1]), None, "again"), out, overwrite=True,
           log=lambda *_: None)
    assert json.loads((out / ENROLLMENT_FILE).read_text())["user_source"] == "again" != first["user_source"]
    assert load_deployed(out).metadata["sg"]["enrollment"]["user_source"] == "again"


def test_base_whose_training_data_are_gone_is_refused(setup, tmp_path):
    data_dir, base, static, _ = setup
    moved = tmp_path / "base"
    shutil.copytree(base, moved)
    for role in ("sg", "dg_online", "dg_full"):  # the models say their data were somewhere else
        meta_path = moved / role / "model.json"
        meta = json.loads(meta_path.read_text())
        meta["training_data"]["data_dir"] = str(tmp_path / "gone")
        meta_path.write_text(json.dumps(meta))
    with pytest.raises(EnrollmentError, match="training data are not available"):
        enroll(moved, UserSamples(static, None, "user"), tmp_path / "out", log=lambda *_: None)
    changed = tmp_path / "changed"
    make_data_dir(changed)
    import h5py

    with h5py.File(changed / STATIC_EULER_FILE, "r+") as f:
        f["Predictors"][0, 0] += 1.0
    for role in ("sg", "dg_online", "dg_full"):
        meta_path = moved / role / "model.json"
        meta = json.loads(meta_path.read_text())
        meta["training_data"]["data_dir"] = str(changed)
        meta_path.write_text(json.dumps(meta))
    with pytest.raises(EnrollmentError, match="differ from those the model was trained on"):
        enroll(moved, UserSamples(static, None, "user"), tmp_path / "out", log=lambda *_: None)
    assert not (tmp_path / "out").exists()


def test_train_records_what_re_derives_its_data(setup):
    data_dir, base, _, _ = setup
    meta = json.loads((base / "sg" / "model.json").read_text())
    assert meta["training_data"] == {"data_dir": str(data_dir.resolve()), "seed": 0,
                                     "exclude_subjects": [EXCLUDED_STATIC], "synthetic_static": False,
                                     "segmented_streams": 4}
    recipe = {k: v for k, v in meta["training_data"].items() if k != "segmented_streams"}
    sources, _ = training_sets(**recipe)
    assert sorted(set(sources["sg"].subjects)) == TRAIN_STATIC  # what every enrolment here re-derived


def test_debug_flag_of_gesture_hri_reaches_enroll(tmp_path, capsys, monkeypatch):
    from gesture_hri.errors import DEBUG_ENV

    monkeypatch.delenv(DEBUG_ENV, raising=False)
    args = ["enroll", "--models", str(tmp_path / "no_models"), "--data", str(tmp_path), "--out", str(tmp_path / "o")]
    assert main(args) == 2
    assert "Traceback" not in capsys.readouterr().err
    monkeypatch.setenv(DEBUG_ENV, "")  # restored afterwards: --debug sets it in this process
    assert main(["--debug", *args]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "error: " in err


@pytest.mark.parametrize("bad", [{"sg_copies": 0}, {"dg_copies": 0}, {"lstm_epochs": 0}, {"lstm_lr": 0.0},
                                 {"min_per_class": -1}, {"min_agreement": 1.5}, {"dg_full_prior_weight": 1.0},
                                 {"dg_motion_frame_min_gain": -0.1}, {"dg_motion_frame_min_gain": 1.0}])
def test_enrolment_params_out_of_range_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):  # the message names the parameter
        EnrollmentParams(**bad)
