"""Feature pipeline: Psi local frame, PV (batch vs incremental), CI, static features, channel scaling."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesture_hri import channels as ch
from gesture_hri.recognition.cubic_resample import CubicResample, cubic_resample
from gesture_hri.recognition.local_frame import LocalFrameTracker, to_local_frame
from gesture_hri.recognition.principal_vector import (IncrementalPrincipalVector, principal_vector,
                                                      prefix_principal_vectors)
from gesture_hri.recognition.sequence_scaler import ChannelScaler
from gesture_hri.recognition.static_features import (FEATURE_NAMES, PAPER_FEATURES, UP_FEATURES, StaticFeatures,
                                                     hand_up, select_static_features)


def _world_sample(local_xyz, local_yaw, yaw0, p0, rng):
    """World-frame sample from a local trajectory, heading yaw0 (deg) and start position p0."""
    c, s = np.cos(np.radians(yaw0)), np.sin(np.radians(yaw0))
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    n = len(local_xyz)
    sample = np.zeros((n, ch.N_CHANNELS))
    sample[:, ch.POSITION] = local_xyz @ rz.T + p0
    sample[:, ch.YAW] = (local_yaw + yaw0 + 180.0) % 360.0 - 180.0  # wrapped to [-180, 180)
    sample[:, ch.PITCH] = np.linspace(10, 30, n)
    sample[:, ch.ROLL] = np.linspace(175, 185, n)
    sample[:, ch.ROLL] = (sample[:, ch.ROLL] + 180.0) % 360.0 - 180.0
    sample[:, ch.GLOVE] = rng.uniform(0, 255, (n, ch.N_GLOVE))
    return sample


def test_local_frame_undoes_rotation_translation_and_wrap():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 50)
    local_xyz = np.c_[30 * t, 10 * np.sin(3 * t), -5 * t]
    local_yaw = 40 * t
    sample = _world_sample(local_xyz, local_yaw, yaw0=170.0, p0=np.array([50.0, -20.0, 10.0]), rng=rng)
    out = to_local_frame(sample)
    np.testing.assert_allclose(out[:, ch.POSITION], local_xyz, atol=1e-9)
    np.testing.assert_allclose(out[:, ch.YAW], local_yaw, atol=1e-9)  # crosses +180 -> -180 in the world frame
    np.testing.assert_allclose(out[:, ch.ROLL], np.linspace(175, 185, 50), atol=1e-9)  # unwrapped
    np.testing.assert_array_equal(out[:, ch.GLOVE], sample[:, ch.GLOVE])


def test_local_frame_forward_motion_maps_to_local_x():
    sample = np.zeros((2, ch.N_CHANNELS))
    sample[:, ch.YAW] = 90.0  # facing world +y
    sample[1, ch.POSITION] = [0.0, 10.0, 0.0]
    np.testing.assert_allclose(to_local_frame(sample)[1, ch.POSITION], [10.0, 0.0, 0.0], atol=1e-12)


def test_local_frame_tracker_matches_batch_on_every_prefix():
    rng = np.random.default_rng(1)
    sample = rng.normal(0, 1, (60, ch.N_CHANNELS))
    sample[:, ch.ORIENTATION] = np.cumsum(rng.normal(0, 40, (60, 3)), axis=0)
    sample[:, ch.ORIENTATION] = (sample[:, ch.ORIENTATION] + 180) % 360 - 180
    tracker = LocalFrameTracker()
    online = np.stack([tracker.push(f) for f in sample])
    np.testing.assert_allclose(online, to_local_frame(sample), atol=1e-9)


def test_local_frame_rejects_bad_shape():
    with pytest.raises(ValueError, match="shape"):
        to_local_frame(np.zeros((5, 27)))


def test_incremental_pv_equals_batch_svd_on_every_prefix():
    rng = np.random.default_rng(2)
    drift = np.outer(np.linspace(0, 5, 80), rng.normal(0, 1, 28))
    frames = rng.normal(0, 1, (80, 28)) * rng.uniform(0.2, 3, 28) + drift
    inc = IncrementalPrincipalVector(28)
    all_prefixes = prefix_principal_vectors(frames)
    for j in range(1, len(frames) + 1):
        pv = inc.push(frames[j - 1])
        batch = principal_vector(frames[:j])
        np.testing.assert_allclose(pv, batch, atol=1e-7)
        np.testing.assert_allclose(all_prefixes[j - 1], batch, atol=1e-7)
    assert np.all(all_prefixes[0] == 0)


def test_pv_sign_convention_and_direction():
    t = np.linspace(-1, 1, 30)[:, None]
    direction = np.array([0.1, -0.9, 0.3])
    expected = -direction / np.linalg.norm(direction)  # largest-magnitude component made positive
    np.testing.assert_allclose(principal_vector(t * direction), expected, atol=1e-12)
    np.testing.assert_allclose(principal_vector(-t * direction), expected, atol=1e-12)


def test_ci_reproduces_samples_at_knots():
    rng = np.random.default_rng(3)
    sample = rng.normal(size=(39, 28))
    out = cubic_resample(sample, 20)
    np.testing.assert_allclose(out, sample[::2], atol=1e-12)
    same = rng.normal(size=(20, 28))
    np.testing.assert_allclose(cubic_resample(same, 20), same, atol=1e-12)
    feats = CubicResample(20).transform([sample, same])
    assert feats.shape == (2, 560)
    np.testing.assert_allclose(feats[0, 28:56], sample[2])  # frame-major flattening


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 9, 20, 21, 57, 150, 401])
def test_ci_is_scipys_not_a_knot_spline(n):
    from scipy.interpolate import CubicSpline

    sample = np.random.default_rng(n).normal(100.0, 40.0, size=(n, 28))
    expected = (np.repeat(sample, 20, axis=0) if n == 1
                else CubicSpline(np.linspace(0, 1, n), sample, axis=0)(np.linspace(0, 1, 20)))
    np.testing.assert_allclose(cubic_resample(sample, 20), expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(cubic_resample(sample[:, :1], 7)[:, 0], cubic_resample(sample, 7)[:, 0])
    if n > 1:
        sample[n // 2, 3] = np.nan
        with pytest.raises(ValueError, match="finite"):
            cubic_resample(sample)


def test_ci_is_exact_for_cubic_trajectories():
    t = np.linspace(0, 1, 57)[:, None]
    sample = np.hstack([t ** 3 - t, 2 * t ** 2, np.ones_like(t)])
    knots = np.linspace(0, 1, 20)[:, None]
    np.testing.assert_allclose(cubic_resample(sample, 20), np.hstack([knots ** 3 - knots, 2 * knots ** 2,
                                                                      np.ones_like(knots)]), atol=1e-9)


@pytest.mark.parametrize("features, width", [(PAPER_FEATURES, 23), (UP_FEATURES, 26)])
def test_static_features_use_training_statistics(static_set, features, width):
    train = static_set.subjects != static_set.subjects.max()
    feats = StaticFeatures(features).fit(static_set.frames[train])
    z_train = feats.transform(static_set.frames[train])
    assert z_train.shape == (train.sum(), width) and len(FEATURE_NAMES[features]) == width
    np.testing.assert_allclose(z_train.mean(axis=0), 0, atol=1e-9)
    np.testing.assert_allclose(z_train.std(axis=0), 1, atol=1e-9)
    raw_test = select_static_features(static_set.frames[~train], features)
    np.testing.assert_array_equal(raw_test[:, :22], static_set.frames[~train][:, 6:])
    np.testing.assert_array_equal(raw_test[:, 22], static_set.frames[~train][:, ch.PITCH])
    np.testing.assert_array_equal(raw_test[:, 23:], hand_up(static_set.frames[~train])[:, :width - 23])
    np.testing.assert_allclose(feats.transform(static_set.frames[~train]), (raw_test - feats.mean_) / feats.scale_)


def test_hand_up_is_the_vertical_in_the_tracker_frame():
    rng = np.random.default_rng(3)
    frames = np.zeros((50, ch.N_CHANNELS))
    frames[:, ch.YAW] = rng.uniform(-180, 180, 50)
    frames[:, ch.PITCH] = rng.uniform(-90, 90, 50)
    frames[:, ch.ROLL] = rng.uniform(-180, 180, 50)
    rotation = Rotation.from_euler("ZYX", frames[:, [ch.YAW, ch.PITCH, ch.ROLL]], degrees=True)
    np.testing.assert_allclose(hand_up(frames), rotation.inv().apply([0.0, 0.0, 1.0]), atol=1e-12)
    turned = frames.copy()
    turned[:, ch.YAW] += 90.0  # the heading does not change it
    np.testing.assert_allclose(hand_up(turned), hand_up(frames), atol=1e-12)
    wrapped = frames.copy()
    wrapped[:, ch.ROLL] -= 360.0  # nor roll's wrap
    np.testing.assert_allclose(hand_up(wrapped), hand_up(frames), atol=1e-12)


def test_unknown_static_feature_set_is_refused():
    with pytest.raises(ValueError, match="unknown static feature set"):
        StaticFeatures("glove").fit(np.zeros((3, ch.N_CHANNELS)))


def test_channel_scaler_constant_channel_keeps_unit_scale():
    samples = [np.c_[np.arange(5.0), np.full(5, 3.0)], np.c_[np.arange(3.0), np.full(3, 3.0)]]
    scaler = ChannelScaler().fit(samples)
    assert scaler.scale_[1] == 1.0
    out = scaler.transform(samples)
    np.testing.assert_allclose(np.concatenate(out)[:, 0].std(), 1.0)
    np.testing.assert_allclose(scaler.transform_frame(samples[0][2]), out[0][2])
