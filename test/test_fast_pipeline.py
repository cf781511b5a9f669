"""The full-gesture models' fast path (`fast_pipeline.pipeline_proba`) gives scikit-learn's probabilities; the
prior blend of an enrolled full-gesture model."""
import json
import pickle

import joblib
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.recognition.compiled_forest import compiled_forest
from gesture_hri.recognition.fast_pipeline import pipeline_proba
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.motion_frame import set_user_rotation
from gesture_hri.recognition.persistence import load_model


@pytest.fixture(scope="module")
def dynamic(static_set):
    return generate_dynamic(n_subjects=2, reps_per_class=3, seed=2, static_set=static_set)


def _crops(dynamic):
    sample = dynamic.samples[0]
    return [sample[k:] for k in (0, 5, 10)] + list(dynamic.samples[1:4])


@pytest.mark.parametrize("features,method", [("ci", "ann+lr"), ("ci", "lr"), ("ci", "ann"), ("pv", "ann+lr"),
                                             ("ci", "et"), ("ci", "rf")])
def test_fast_path_equals_scikit_learn(dynamic, features, method):
    model = FullGestureClassifier(features, method, n_knots=12).fit(dynamic.samples, dynamic.labels)
    size = len(pickle.dumps(model))
    crops = _crops(dynamic)
    fast = pipeline_proba(model.pipeline_, crops)
    assert fast is not None and fast.shape == (len(crops), len(model.classes_))
    np.testing.assert_allclose(fast, model.pipeline_.predict_proba(crops), rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.predict_proba(crops), fast, rtol=0, atol=0)
    if method in ("et", "rf"):  # the forest compiled once, not stored in the model's pickle
        head = model.pipeline_.steps[-1][1]
        assert compiled_forest(head) is compiled_forest(head)
        assert len(pickle.dumps(model)) == size
        np.testing.assert_allclose(pickle.loads(pickle.dumps(model)).predict_proba(crops), fast, rtol=0, atol=0)
    set_user_rotation(model, Rotation.from_rotvec([0.0, 0.0, 0.6]).as_matrix())  # enrolment's motion frame
    np.testing.assert_allclose(pipeline_proba(model.pipeline_, crops), model.pipeline_.predict_proba(crops),
                               rtol=0, atol=1e-9)


def test_other_heads_and_bad_samples_take_scikit_learn_s_path(dynamic):
    model = FullGestureClassifier("ci", "lda", n_knots=12).fit(dynamic.samples, dynamic.labels)
    crops = _crops(dynamic)
    assert pipeline_proba(model.pipeline_, crops) is None
    np.testing.assert_array_equal(model.predict_proba(crops), model.pipeline_.predict_proba(crops))
    lr = FullGestureClassifier("ci", "lr", n_knots=12).fit(dynamic.samples, dynamic.labels)
    bad = crops[0].copy()
    bad[3, 7] = np.nan
    assert pipeline_proba(lr.pipeline_, [bad]) is None
    with pytest.raises(ValueError, match="finite"):
        lr.predict_proba([bad])


def test_a_prior_blends_in_by_its_weight_and_survives_save_and_load(dynamic, tmp_path):
    X, y = dynamic.samples, dynamic.labels
    prior = FullGestureClassifier("ci", "lr", n_knots=12, seed=1).fit(X[::2], y[::2])
    blended = FullGestureClassifier("ci", "lr", n_knots=12, prior_weight=0.25).fit(X, y, prior=prior)
    alone = FullGestureClassifier("ci", "lr", n_knots=12).fit(X, y)
    crops = _crops(dynamic)
    logp = 0.75 * np.log(alone.predict_proba(crops)) + 0.25 * np.log(prior.predict_proba(crops))
    expected = np.exp(logp) / np.exp(logp).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(blended.predict_proba(crops), expected, atol=1e-9)
    assert blended.prior_ is not prior.pipeline_  # a copy: a user's motion frame set on it stays its own
    again = FullGestureClassifier("ci", "lr", n_knots=12, prior_weight=0.5).fit(X, y, prior=blended)
    np.testing.assert_allclose(pipeline_proba(again.prior_, crops), prior.predict_proba(crops), rtol=0, atol=0)
    # ... the prior's own prior: the population model stays the prior
    set_user_rotation(blended, Rotation.from_rotvec([0.0, 0.0, 0.3]).as_matrix())
    assert prior.pipeline_.named_steps["channelscaler"].rotation_ is None
    assert blended.prior_.named_steps["channelscaler"].rotation_ is not None
    set_user_rotation(blended, None)
    blended.save(tmp_path / "m")
    loaded, meta = load_model(tmp_path / "m")
    assert meta["params"]["prior_weight"] == 0.25
    np.testing.assert_allclose(loaded.predict_proba(crops), blended.predict_proba(crops), atol=1e-12)
    with pytest.raises(ValueError, match="prior"):
        FullGestureClassifier("ci", "lr", prior_weight=0.5).fit(X, y)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        FullGestureClassifier("ci", "lr", prior_weight=1.0).fit(X, y, prior=prior)
    fewer = np.isin(y, np.unique(y)[:-1])
    with pytest.raises(ValueError, match="classes"):
        FullGestureClassifier("ci", "lr", prior_weight=0.5).fit([s for s, k in zip(X, fewer) if k], y[fewer],
                                                                prior=prior)


def test_proba_power_sharpens_the_scores_keeps_their_order_and_older_files_load_without_it(dynamic, tmp_path):
    X, y = dynamic.samples, dynamic.labels
    soft = FullGestureClassifier("ci", "et", n_knots=12).fit(X, y)
    sharp = FullGestureClassifier("ci", "et", n_knots=12, proba_power=4.0).fit(X, y)
    crops = _crops(dynamic)
    p = soft.predict_proba(crops)
    expected = p ** 4 / (p ** 4).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(sharp.predict_proba(crops), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(sharp.predict(crops), soft.predict(crops))
    assert (sharp.predict_proba(crops).max(axis=1) >= p.max(axis=1) - 1e-12).all()
    for bad in (0.0, -1.0, 11.0):
        with pytest.raises(ValueError, match="proba_power"):
            FullGestureClassifier("ci", "lr", proba_power=bad).fit(X, y)
    # a file written before the option: its scores as they were (power 1)
    sharp.save(tmp_path / "m")
    meta_path = tmp_path / "m" / "model.json"
    meta = json.loads(meta_path.read_text())
    del meta["params"]["proba_power"]
    meta_path.write_text(json.dumps(meta))
    del sharp.__dict__["proba_power"]
    joblib.dump(sharp, tmp_path / "m" / "model.joblib")
    loaded, _ = load_model(tmp_path / "m")
    assert loaded.proba_power == 1.0
    np.testing.assert_allclose(loaded.predict_proba(crops), p, rtol=0, atol=1e-12)


def test_the_shipped_block_settings_are_the_nodes_defaults_and_another_full_model_is_named():
    from gesture_hri.online.dynamic_block import (BUFFER_FRAMES, LEAD_CROPS, MIN_EXCURSION_CM, MOTION_CROP,
                                                  ONLINE_WEIGHT, shipped_block_settings)
    from gesture_hri.recognition.full_models import DEPLOYED_FULL_HEAD, full_model_mismatch

    assert shipped_block_settings() == {"buffer_frames": BUFFER_FRAMES, "min_excursion_cm": MIN_EXCURSION_CM,
                                        "online_weight": ONLINE_WEIGHT, "lead_crops": LEAD_CROPS,
                                        "motion_crop": MOTION_CROP}
    assert full_model_mismatch(FullGestureClassifier("ci", **DEPLOYED_FULL_HEAD)) is None
    mismatch = full_model_mismatch(FullGestureClassifier("ci", "ann+lr"))
    assert "method 'ann+lr' (shipped: 'et')" in mismatch and "proba_power 1.0 (shipped: 4.0)" in mismatch


def test_enrolment_refits_a_sharpened_forest_with_the_base_as_its_unsharpened_prior(dynamic):
    from gesture_hri.recognition.enrollment import EnrollmentParams, _adapt

    X, y = dynamic.samples, dynamic.labels
    base = FullGestureClassifier("ci", "et", n_knots=12, proba_power=4.0).fit(X[::2], y[::2])
    params = EnrollmentParams()
    enrolled = _adapt("dg_full", base, (X[::2], y[::2], None), X[1::2], y[1::2], params)
    assert enrolled.proba_power == 4.0 and enrolled.prior_weight == params.dg_full_prior_weight
    crops = _crops(dynamic)
    own, prior = pipeline_proba(enrolled.pipeline_, crops), pipeline_proba(base.pipeline_, crops)
    blend = np.exp((1 - params.dg_full_prior_weight) * np.log(np.clip(own, 1e-6, 1))
                   + params.dg_full_prior_weight * np.log(np.clip(prior, 1e-6, 1)))
    blend /= blend.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(enrolled.predict_proba(crops), blend ** 4 / (blend ** 4).sum(axis=1, keepdims=True),
                               rtol=0, atol=1e-9)
