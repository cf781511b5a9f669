"""Augmentation (determinism, bounds), CompiledForest == scikit-learn, user calibration, augmented models."""
import dataclasses

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier

from gesture_hri import channels as ch
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.recognition.augmentation import (AugmentationRanges, add_epenthesis, augment_dynamic_sample,
                                                  augment_static_frames, expand_dynamic, expand_static)
from gesture_hri.recognition import static_models
from gesture_hri.recognition.compiled_forest import CompiledForest, compiled_forest
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.persistence import load_model
from gesture_hri.recognition.static_models import StaticGestureClassifier

torch.set_num_threads(2)


@pytest.fixture(scope="module")
def small_dynamic(static_set):
    return generate_dynamic(n_subjects=2, reps_per_class=3, seed=1, static_set=static_set)


def test_static_augmentation_is_seeded_and_only_touches_glove_and_pitch(static_set):
    frames = static_set.frames[:40]
    a, b = augment_static_frames(frames, 3), augment_static_frames(frames, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, augment_static_frames(frames, 4))
    untouched = np.setdiff1d(np.arange(ch.N_CHANNELS), np.r_[np.arange(ch.N_CHANNELS)[ch.GLOVE], ch.PITCH])
    np.testing.assert_array_equal(a[:, untouched], frames[:, untouched])
    assert not np.allclose(a[:, ch.GLOVE], frames[:, ch.GLOVE])
    X, y = expand_static(frames, static_set.labels[:40], copies=2, seed=0)
    assert X.shape == (120, ch.N_CHANNELS) and np.array_equal(y, np.tile(static_set.labels[:40], 3))
    np.testing.assert_array_equal(X[:40], frames)


def test_dynamic_augmentation_is_seeded_and_keeps_lengths_in_range(small_dynamic):
    sample = small_dynamic.samples[0]
    a = augment_dynamic_sample(sample, np.random.default_rng(7))
    np.testing.assert_array_equal(a, augment_dynamic_sample(sample, np.random.default_rng(7)))
    assert a.shape[1] == ch.N_CHANNELS and 20 <= len(a) <= 224
    np.testing.assert_allclose(a[0, ch.POSITION], sample[0, ch.POSITION])  # the start point stays put
    assert not np.allclose(a[-1, ch.GLOVE], sample[-1, ch.GLOVE])
    samples, y = expand_dynamic(small_dynamic.samples[:5], small_dynamic.labels[:5], copies=2, seed=1)
    assert len(samples) == 15 and np.array_equal(y, np.tile(small_dynamic.labels[:5], 3))
    assert samples[0] is small_dynamic.samples[0]
    with pytest.raises(ValueError, match=">= 2 frames"):
        augment_dynamic_sample(sample[:1], 0)


def test_dynamic_augmentation_tilts_the_motion_rigidly(small_dynamic):
    sample = small_dynamic.samples[0]
    only_tilt = AugmentationRanges(glove_gain=0.0, glove_offset=0.0, speed=0.0, warp=0.0, amplitude=0.0, yaw_deg=0.0,
                                   tilt_deg=0.0, motion_tilt_deg=30.0)
    out = augment_dynamic_sample(sample, np.random.default_rng(1), only_tilt)
    np.testing.assert_allclose(out[0, ch.POSITION], sample[0, ch.POSITION], atol=1e-9)  # about the start point
    before, after = (s[:, ch.POSITION] - s[0, ch.POSITION] for s in (sample, out))
    turn, _ = Rotation.align_vectors(after, before)
    np.testing.assert_allclose(turn.apply(before), after, atol=1e-6)  # rigid
    assert abs(turn.as_rotvec()[2]) < 1e-6 < np.linalg.norm(turn.as_rotvec())  # about a horizontal axis
    np.testing.assert_allclose(out[:, 3:], sample[:, 3:], atol=1e-9)  # orientation and glove untouched
    assert np.abs(after[:, 2] - before[:, 2]).max() > 1.0  # the path leaves its plane (cm)
    flat = dataclasses.replace(only_tilt, motion_tilt_deg=0.0)
    np.testing.assert_allclose(augment_dynamic_sample(sample, np.random.default_rng(1), flat), sample, atol=1e-9)


@pytest.mark.parametrize("forest", [RandomForestClassifier(n_estimators=20, random_state=0),
                                    ExtraTreesClassifier(n_estimators=20, max_features=0.3, random_state=0)])
def test_compiled_forest_equals_sklearn_predict_proba(static_set, forest):
    X = static_set.frames[:, 6:]
    forest.fit(X[::3], static_set.labels[::3])
    fast = CompiledForest(forest)
    np.testing.assert_allclose(fast.predict_proba(X[1::3]), forest.predict_proba(X[1::3]), atol=1e-12)
    np.testing.assert_allclose(fast.predict_proba(X[5]), forest.predict_proba(X[5:6]), atol=1e-12)
    np.testing.assert_array_equal(fast.predict(X[1::3]), forest.predict(X[1::3]))
    with pytest.raises(ValueError, match="fitted"):
        CompiledForest(RandomForestClassifier())


def test_static_extra_trees_uses_compiled_forest_and_survives_save_load(static_set, tmp_path, monkeypatch):
    model = StaticGestureClassifier("et", seed=0).fit(static_set.frames[::3], static_set.labels[::3])
    frames = static_set.frames[1::7]
    expected = model.head_.predict_proba(model.features_.transform(frames))
    asked = []  # the forests evaluated through `compiled_forest` (its side cache, as the full-gesture forests)
    monkeypatch.setattr(static_models, "compiled_forest",
                        lambda forest: asked.append(forest) or compiled_forest(forest))
    np.testing.assert_allclose(model.predict_proba(frames), expected, atol=1e-12)
    assert asked == [model.head_]
    model.save(tmp_path / "sg", class_names=static_set.class_names)
    loaded, _ = load_model(tmp_path / "sg")
    assert "compiled_" not in vars(loaded)  # nothing compiled in the file
    np.testing.assert_allclose(loaded.predict_proba(frames), expected, atol=1e-12)
    legacy = dict(vars(model), compiled_=True)  # the state files kept before 2026-12-25
    old = StaticGestureClassifier.__new__(StaticGestureClassifier)
    old.__setstate__(legacy)
    assert "compiled_" not in vars(old)
    np.testing.assert_allclose(old.predict_proba(frames), expected, atol=1e-12)


def test_user_calibration_needs_subjects_and_a_calibration(static_set):
    frames, y, subjects = static_set.frames[::3], static_set.labels[::3], static_set.subjects[::3]
    with pytest.raises(ValueError, match="subjects"):
        StaticGestureClassifier("et", user_calibration=True).fit(frames, y)
    model = StaticGestureClassifier("et", user_calibration=True).fit(frames, y, subjects=subjects)
    assert "user_calibration" in model.feature_config()
    with pytest.raises(RuntimeError, match="calibrate"):
        model.predict_proba(frames[:2])
    user = static_set.frames[static_set.subjects == np.unique(static_set.subjects)[2]]  # UC2017 subject 3
    proba = model.calibrate(user).predict_proba(user[:5])
    assert proba.shape == (5, 24) and np.allclose(proba.sum(axis=1), 1.0)
    # a glove that reads uniformly higher on this user gives the same answer after calibration
    shifted = user + np.r_[np.zeros(6), np.full(22, 20.0)]
    np.testing.assert_allclose(model.calibrate(shifted).predict_proba(shifted[:5]), proba, atol=1e-9)
    with pytest.raises(ValueError, match="without user_calibration"):
        StaticGestureClassifier("nb").fit(frames, y).calibrate(user)


def test_augmented_lstm_step_equals_batch_and_is_deterministic(small_dynamic):
    make = lambda: SequenceNetClassifier("lstm", dense=16, hidden=12, epochs=2, augment=1, schedule="onecycle",
                                         clip=1.0, seed=2)
    model = make().fit(small_dynamic.samples, small_dynamic.labels)
    sample = small_dynamic.samples[3]
    batch = model.predict_proba_prefixes(sample, list(range(1, len(sample) + 1)))
    state = model.start()
    for n, frame in enumerate(sample, start=1):
        np.testing.assert_allclose(model.step(state, frame), batch[n - 1], atol=1e-5)
    again = make().fit(small_dynamic.samples, small_dynamic.labels)
    np.testing.assert_allclose(again.predict_proba_prefixes(sample, [len(sample)]), batch[-1:], atol=1e-6)
    with pytest.raises(ValueError, match="schedule"):
        SequenceNetClassifier("lstm", schedule="cosine").fit(small_dynamic.samples, small_dynamic.labels)


def test_augmented_full_gesture_model_is_deterministic(small_dynamic):
    fit = lambda: FullGestureClassifier("ci", "ann+lr", augment=1, seed=0).fit(small_dynamic.samples,
                                                                                small_dynamic.labels)
    a, b = fit(), fit()
    proba = a.predict_proba(small_dynamic.samples[:4])
    assert proba.shape == (4, 10)
    np.testing.assert_allclose(proba, b.predict_proba(small_dynamic.samples[:4]), atol=1e-9)


def test_calibrated_split_evaluation_calibrates_every_user(static_set):
    from functools import partial

    from gesture_hri.recognition.evaluation import evaluate_split_calibrated
    from gesture_hri.recognition.protocol import paper_split
    data = static_set.subset(np.arange(0, len(static_set), 2))
    split = paper_split(data.labels, data.subjects, seed=0)
    factory = partial(StaticGestureClassifier, "et", 0, user_calibration=True)
    row = evaluate_split_calibrated("ET+cal", factory, data, split)
    assert row["train"] > 0.95 and 0.5 < row["other"] <= 1.0
    assert row["fitted"].calibration_ is not None


def test_models_pickled_before_the_new_options_still_load(static_set, small_dynamic):
    import pickle
    sg = StaticGestureClassifier("nb").fit(static_set.frames[::5], static_set.labels[::5])
    full = FullGestureClassifier("ci", "lda").fit(small_dynamic.samples, small_dynamic.labels)
    for model, new in ((sg, ("augment", "user_calibration")), (full, ("augment",))):
        for name in new:
            del model.__dict__[name]  # as written by the code before these options existed
        loaded = pickle.loads(pickle.dumps(model))
        assert all(name in loaded.get_params() for name in new)
        assert loaded.feature_config() == type(loaded)().feature_config()


def test_epenthesis_leads_into_and_out_of_the_unchanged_gesture():
    rng = np.random.default_rng(3)
    sample = np.cumsum(rng.normal(size=(80, 28)), axis=0)
    poses = rng.normal(size=(10, 28))
    always = AugmentationRanges(lead_p=1.0, trail_p=1.0, epenthesis_s=(0.5, 0.5), epenthesis_cm=(4.0, 4.0))
    out = add_epenthesis(sample, 0, poses, always)
    assert len(out) == 80 + 2 * 51
    np.testing.assert_array_equal(out[51:131], sample)  # the gesture itself is untouched
    for rest, end in ((out[0], sample[0]), (out[-1], sample[-1])):
        assert np.linalg.norm(rest[:3] - end[:3]) == pytest.approx(4.0)  # a resting pose 4 cm away
        assert any(np.allclose(rest[6:], p[6:]) for p in poses)  # with another sample's hand shape
    steps = np.linalg.norm(np.diff(out[:52, :3], axis=0), axis=1)
    assert steps[0] < steps[25] and steps[-1] < steps[25]  # minimum jerk: slow at both ends
    never = AugmentationRanges(lead_p=0.0, trail_p=0.0)
    np.testing.assert_array_equal(add_epenthesis(sample, 0, poses, never), sample)
