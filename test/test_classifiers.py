"""Classifiers: incremental step == batch prefix, save/load round trip, format errors, paper-protocol RF."""
import json

import joblib
import numpy as np
import pytest
import torch

from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_pv import PVOnlineClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.persistence import ModelFormatError, load_model
from gesture_hri.recognition.protocol import paper_split
from gesture_hri.recognition.static_models import StaticGestureClassifier

torch.set_num_threads(2)


@pytest.fixture(scope="module")
def small_dynamic(static_set):
    return generate_dynamic(n_subjects=2, reps_per_class=3, seed=1, static_set=static_set)


ONLINE_MODELS = {
    "pv-knn": lambda: PVOnlineClassifier("knn", prefix_stride=5),
    "pv-ann": lambda: PVOnlineClassifier("ann", prefix_stride=5),
    "lstm": lambda: SequenceNetClassifier("lstm", dense=16, hidden=12, epochs=2),
    "cnn": lambda: SequenceNetClassifier("cnn", dense=16, hidden=8, epochs=2),
    "rocket": lambda: RocketOnlineClassifier(kernels_per_dilation=4, n_biases=2, prefix_stride=10),
}


@pytest.fixture(scope="module")
def fitted_online(small_dynamic):
    return {name: make().fit(small_dynamic.samples, small_dynamic.labels) for name, make in ONLINE_MODELS.items()}


@pytest.mark.parametrize("name", list(ONLINE_MODELS))
def test_incremental_step_equals_batch_prefix(name, fitted_online, small_dynamic):
    model = fitted_online[name]
    for sample in small_dynamic.samples[:2]:
        state = model.start()
        batch = model.predict_proba_prefixes(sample, list(range(1, len(sample) + 1)))
        for n, frame in enumerate(sample, start=1):
            step = model.step(state, frame)
            assert step.shape == (10,)
            np.testing.assert_allclose(step, batch[n - 1], atol=1e-5, err_msg=f"{name} prefix {n}")
        np.testing.assert_allclose(model.predict_proba_prefix(sample, 7), batch[6], atol=1e-6)


@pytest.mark.parametrize("name", ["lstm", "rocket", "pv-ann"])
def test_online_save_load_round_trip(name, fitted_online, small_dynamic, tmp_path):
    model = fitted_online[name]
    model.save(tmp_path / name, class_names=small_dynamic.class_names, synthetic=True)
    loaded = type(model).load(tmp_path / name)
    np.testing.assert_array_equal(loaded.predict_proba(small_dynamic.samples[:5]),
                                  model.predict_proba(small_dynamic.samples[:5]))
    state = loaded.start()
    for frame in small_dynamic.samples[0][:5]:
        out = loaded.step(state, frame)
    np.testing.assert_allclose(out, model.predict_proba_prefix(small_dynamic.samples[0], 5), atol=1e-5)


def test_static_and_full_round_trip_and_metadata(static_set, small_dynamic, tmp_path):
    sg = StaticGestureClassifier("ann", seed=0).fit(static_set.frames[::4], static_set.labels[::4])
    sg.save(tmp_path / "sg", class_names=static_set.class_names, data_hash="abc")
    loaded, meta = load_model(tmp_path / "sg")
    frames = static_set.frames[:50]
    np.testing.assert_array_equal(loaded.predict_proba(frames), sg.predict_proba(frames))
    assert meta["class_names"][0] == "SG1" and meta["data_hash"] == "abc"
    assert meta["feature_config"]["features"] == "glove22+pitch+up"
    full = FullGestureClassifier("ci", "lda").fit(small_dynamic.samples, small_dynamic.labels)
    full.save(tmp_path / "full")
    np.testing.assert_array_equal(FullGestureClassifier.load(tmp_path / "full").predict(small_dynamic.samples),
                                  full.predict(small_dynamic.samples))


def test_static_model_files_from_before_feature_sets_load_with_the_papers_features(static_set, tmp_path):
    model = StaticGestureClassifier("nb", features="glove22+pitch").fit(static_set.frames, static_set.labels)
    model.save(tmp_path / "m")
    meta_path = tmp_path / "m" / "model.json"
    meta = json.loads(meta_path.read_text())
    del meta["params"]["features"]  # as written before the option existed
    meta_path.write_text(json.dumps(meta))
    del model.__dict__["features"], model.features_.__dict__["features"]
    joblib.dump(model, tmp_path / "m" / "model.joblib")
    loaded, meta = load_model(tmp_path / "m")
    assert loaded.features == loaded.features_.features == "glove22+pitch"
    assert meta["feature_config"]["features"] == "glove22+pitch"
    np.testing.assert_array_equal(loaded.predict_proba(static_set.frames[:40]),
                                  StaticGestureClassifier("nb", features="glove22+pitch").fit(
                                      static_set.frames, static_set.labels).predict_proba(static_set.frames[:40]))


def test_load_rejects_other_feature_configuration_and_corrupt_files(static_set, tmp_path):
    model = StaticGestureClassifier("nb").fit(static_set.frames, static_set.labels)
    model.save(tmp_path / "m")
    meta_path = tmp_path / "m" / "model.json"
    meta = json.loads(meta_path.read_text())
    meta["feature_config"]["features"] = "glove22"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(ModelFormatError, match="feature configuration"):
        load_model(tmp_path / "m")
    model.save(tmp_path / "c")
    (tmp_path / "c" / "model.joblib").write_bytes(b"not a pickle")
    with pytest.raises(ModelFormatError, match="corrupt estimator"):
        load_model(tmp_path / "c")
    (tmp_path / "c" / "model.json").write_text("{")
    with pytest.raises(ModelFormatError, match="corrupt metadata"):
        load_model(tmp_path / "c")
    with pytest.raises(ModelFormatError, match="no model metadata"):
        load_model(tmp_path / "missing")
    model.save(tmp_path / "ok")
    with pytest.raises(ModelFormatError, match="not a FullGestureClassifier"):
        FullGestureClassifier.load(tmp_path / "ok")


def test_paper_protocol_random_forest_on_trained_subjects(uc2017_static):
    """The paper's accuracy on the real SG24 recordings: needs UC2017."""
    static_set = uc2017_static
    split = paper_split(static_set.labels, static_set.subjects, seed=0)
    assert split.other_subject not in static_set.subjects[split.train]
    rf = StaticGestureClassifier("rf", seed=0).fit(static_set.frames[split.train], static_set.labels[split.train])
    acc = np.mean(rf.predict(static_set.frames[split.test]) == static_set.labels[split.test])
    assert acc >= 0.93, f"RF test accuracy on trained subjects {acc:.3f}"


def test_unknown_method_is_a_clear_error(static_set):
    with pytest.raises(ValueError, match="unknown static method"):
        StaticGestureClassifier("xgb").fit(static_set.frames[:30], static_set.labels[:30])
