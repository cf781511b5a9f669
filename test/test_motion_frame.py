"""The user's motion frame (gesture_hri.recognition.motion_frame): fit, and how the DG models apply it."""
import json
from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from gesture_hri import channels as ch
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.synthetic_static import generate_static
from gesture_hri.recognition.enrollment import user_motion_frame
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.motion_frame import (MIN_GAIN, class_templates, fit_user_rotation, in_user_frame,
                                                  path_points, rotation_deg, scaler_of, set_user_rotation)
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.sequence_scaler import ChannelScaler


def dynamic_set(n_subjects=2, reps=3):
    return generate_dynamic(n_subjects=n_subjects, reps_per_class=reps, seed=0,
                            static_set=generate_static(n_subjects=2, reps_per_class=2, seed=0))


def rotated(sample, matrix):
    """``sample`` performed along rotated axes: its local-frame path turned by ``matrix`` (world frame kept)."""
    sample = np.array(sample, dtype=np.float64)
    yaw0 = np.radians(sample[0, ch.YAW])
    to_world = Rotation.from_euler("z", yaw0).as_matrix()
    local = in_user_frame(sample, np.eye(3))[:, ch.POSITION] @ np.asarray(matrix).T
    sample[:, ch.POSITION] = sample[0, ch.POSITION] + local @ to_world.T
    return sample


def test_the_fit_recovers_the_rotation_a_user_performs_the_population_s_gestures_with():
    data = dynamic_set()
    templates = class_templates(data.samples, data.labels)
    assert sorted(templates) == list(range(1, 11)) and templates[1].shape == (16, 3)
    tilt = Rotation.from_rotvec(np.radians([10.0, -25.0, 30.0])).as_matrix()
    user = [rotated(s, tilt) for s in data.samples[:20]]
    assert np.allclose(path_points(user[0]), path_points(data.samples[0]) @ tilt.T, atol=1e-9)
    matrix, before, after = fit_user_rotation(user, data.labels[:20], templates)
    assert rotation_deg(matrix @ tilt) < 8.0, rotation_deg(matrix @ tilt)  # undoes the tilt (up to the spread)
    assert after < 0.9 * before
    plain, before, after = fit_user_rotation(data.samples[:20], data.labels[:20], templates)
    assert rotation_deg(plain) < 8.0 and np.isfinite(before) and after <= before  # least squares: never farther
    identity, nan, _ = fit_user_rotation(data.samples[:1], data.labels[:1], templates)  # one sample: no fit
    assert np.array_equal(identity, np.eye(3)) and np.isnan(nan)
    ignored, _, _ = fit_user_rotation(user[:20], np.full(20, 11), templates)  # labels without a template
    assert np.array_equal(ignored, np.eye(3))


def test_the_scaler_rotates_positions_only_in_batch_and_frame_by_frame_alike():
    rng = np.random.default_rng(0)
    samples = [rng.normal(size=(30, ch.N_CHANNELS)) for _ in range(4)]
    scaler = ChannelScaler().fit(samples)
    plain = scaler.transform(samples[:1])[0]
    matrix = Rotation.from_rotvec([0.2, 0.1, -0.4]).as_matrix()
    scaler.rotation_ = matrix
    turned = scaler.transform(samples[:1])[0]
    assert np.allclose(turned[:, 3:], plain[:, 3:])  # orientation and glove untouched
    expected = ((samples[0][:, ch.POSITION] @ matrix.T) - scaler.mean_[ch.POSITION]) / scaler.scale_[ch.POSITION]
    assert np.allclose(turned[:, ch.POSITION], expected)
    assert np.allclose(np.stack([scaler.transform_frame(f) for f in samples[0]]), turned)


def test_a_model_with_a_user_s_motion_frame_classifies_the_user_s_gestures_as_turned_back():
    data = dynamic_set()
    tilt = Rotation.from_rotvec(np.radians([0.0, 0.0, 50.0])).as_matrix()
    user = [rotated(s, tilt) for s in data.samples[:6]]
    for model in (FullGestureClassifier("ci", "lr").fit(data.samples, data.labels),
                  SequenceNetClassifier("lstm", dense=8, hidden=8, epochs=1).fit(data.samples, data.labels)):
        expected = [in_user_frame(s, tilt.T) for s in user]
        plain = (model.predict_proba(expected) if not model.online
                 else np.stack([model.predict_proba_prefixes(s, [len(s)])[0] for s in expected]))
        set_user_rotation(model, tilt.T)
        assert np.allclose(scaler_of(model).rotation_, tilt.T)
        if model.online:  # live (frame by frame) and offline (whole prefixes) give the same, rotated
            state, live = model.start(), None
            for frame in user[0]:
                live = model.step(state, frame)
            assert np.allclose(live, model.predict_proba_prefixes(user[0], [len(user[0])])[0], atol=1e-5)
            assert np.allclose(live, plain[0], atol=1e-5)
        else:
            assert np.allclose(model.predict_proba(user), plain)
        set_user_rotation(model, None)
        assert scaler_of(model).rotation_ is None


def with_lead_in(sample, direction_cm, frames=60):
    """``sample`` preceded by a slow, straight lead-in ending at its first frame (a session block's start)."""
    sample = np.asarray(sample, dtype=np.float64)
    lead = np.repeat(sample[:1], frames, axis=0)
    lead[:, ch.POSITION] = sample[0, ch.POSITION] - np.outer(np.linspace(1.0, 0.0, frames), direction_cm)
    return np.vstack([lead, sample])


def test_enrolment_fits_the_motion_frame_on_the_gestures_movement_not_on_the_blocks_lead_in():
    data = dynamic_set()
    base = SimpleNamespace(data={"dg_full": data}, split={"dg_full": (np.arange(len(data)), np.arange(0))})
    tilt = Rotation.from_rotvec(np.radians([10.0, -25.0, 30.0])).as_matrix()
    rng = np.random.default_rng(3)
    blocks = [with_lead_in(rotated(s, tilt), rng.normal(0.0, 8.0, 3)) for s in data.samples[:20]]
    matrix, record = user_motion_frame(base, blocks, data.labels[:20])
    assert record["used"] and rotation_deg(matrix @ tilt) < 10.0, rotation_deg(matrix @ tilt)  # 5 on clean samples
    assert np.allclose(record["matrix"], matrix, atol=1e-6) and record["rms_cm"] <= record["rms_cm_without"]
    # a user who moves as the templates do (a training performer against its own samples' mean paths, its samples
    # among them): the fit takes only noise off, and no rotation is used
    own = np.flatnonzero(data.subjects == data.subjects[0])
    base_own = SimpleNamespace(data={"dg_full": data}, split={"dg_full": (own, np.arange(0))})
    plain = [with_lead_in(data.samples[i], rng.normal(0.0, 8.0, 3)) for i in own[:20]]
    rotation, record = user_motion_frame(base_own, plain, data.labels[own[:20]])
    assert rotation is None and not record["used"] and "noise" in record["reason"]
    assert record["rms_cm"] > (1 - MIN_GAIN) * record["rms_cm_without"]
    used, _ = user_motion_frame(base_own, plain, data.labels[own[:20]], min_gain=0.0)  # the gate is what kept it
    assert used is not None
    # one sample: no fit, and a record that is valid JSON (no NaN)
    rotation, record = user_motion_frame(base, blocks[:1], data.labels[:1])
    assert rotation is None and not record["used"] and record["rms_cm"] is None
    json.dumps(record, allow_nan=False)
    whole, _, _ = fit_user_rotation(blocks, data.labels[:20], class_templates(data.samples, data.labels))
    assert rotation_deg(whole @ tilt) > 2 * rotation_deg(matrix @ tilt)  # the lead-ins pull the whole blocks' fit
