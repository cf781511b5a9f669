"""Training-set augmentation: simulated user-to-user variation of glove fit and motion style.

Used on training samples only (never on evaluation data). Every function takes a
``numpy.random.Generator`` or a seed, so results are reproducible.

- `augment_static_frames`: glove gain / offset (global and per sensor: how the glove
  sits on the hand) and a hand-pitch offset.
- `augment_dynamic_sample`: speed change and smooth time warp, amplitude scaling
  (global and per axis), a rotation of the motion about the vertical axis and a tilt
  of it about a horizontal one (people move along their own slanted axes), hand
  pitch / roll offsets and the glove changes above.
- `add_epenthesis`: movement epenthesis around a gesture — a minimum-jerk transition
  in from a nearby resting pose (and sometimes out to another), as the paper's DG
  samples include it and as the segmentation's dynamic blocks begin.
- `expand_static` / `expand_dynamic`: the training set plus ``copies`` augmented copies.
"""
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import interp1d
from scipy.spatial.transform import Rotation

from gesture_hri import channels as ch
from gesture_hri.stream.compose import HAND_RATE_HZ, transition_frames

MIN_FRAMES, MAX_FRAMES = 20, 224
MAX_FRAMES_WITH_EPENTHESIS = 360


@dataclass(frozen=True)
class AugmentationRanges:
    """Standard deviations of the simulated variations (log-scale for gains and speeds)."""

    glove_gain: float = 0.10      # log-std of the glove gain (global; half of it per sensor)
    glove_offset: float = 8.0     # raw glove units (global; half of it per sensor)
    pitch_deg: float = 10.0       # static: hand pitch offset
    speed: float = 0.20           # log-std of the duration factor
    warp: float = 0.10            # amplitude of the smooth time warp (fraction of the duration)
    amplitude: float = 0.15       # log-std of the motion amplitude (global; half of it per axis)
    yaw_deg: float = 15.0         # rotation of the motion about the vertical axis
    motion_tilt_deg: float = 15.0  # tilt of the motion about a random horizontal axis
    tilt_deg: float = 12.0        # dynamic: hand pitch / roll offsets
    lead_p: float = 0.7           # probability of a transition into the gesture (movement epenthesis)
    trail_p: float = 0.3          # probability of a transition out of it
    epenthesis_s: tuple = (0.3, 0.9)      # duration of each transition
    epenthesis_cm: tuple = (0.5, 6.0)     # distance of the resting pose from the gesture's end
    epenthesis_turn_deg: float = 12.0     # yaw change over a transition (uniform +-)


DEFAULT_RANGES = AugmentationRanges()


def _glove(glove, rng, r: AugmentationRanges, n_rows: int):
    """Per-row global and per-sensor gain and offset applied to glove values (n, 22)."""
    n_sensors = glove.shape[-1]
    gain = rng.lognormal(0.0, r.glove_gain, (n_rows, 1)) * rng.normal(1.0, r.glove_gain / 2, (n_rows, n_sensors))
    offset = rng.normal(0.0, r.glove_offset, (n_rows, 1)) + rng.normal(0.0, r.glove_offset / 2, (n_rows, n_sensors))
    return glove * gain + offset


def augment_static_frames(frames, rng, ranges: AugmentationRanges = DEFAULT_RANGES) -> np.ndarray:
    """(N, 28) frames -> augmented copy: each frame gets its own glove fit and pitch offset."""
    rng = np.random.default_rng(rng)
    out = np.array(frames, dtype=np.float64, copy=True)
    out[:, ch.GLOVE] = _glove(out[:, ch.GLOVE], rng, ranges, len(out))
    out[:, ch.PITCH] += rng.normal(0.0, ranges.pitch_deg, len(out))
    return out


def _rot_z(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _tilt(rng, sd_deg: float) -> np.ndarray:
    """Rotation by a normal(0, ``sd_deg``) angle about a random horizontal axis."""
    heading = rng.uniform(0.0, 2.0 * np.pi)
    return Rotation.from_rotvec(np.array([np.cos(heading), np.sin(heading), 0.0])
                                * np.radians(rng.normal(0.0, sd_deg))).as_matrix()


def augment_dynamic_sample(sample, rng, ranges: AugmentationRanges = DEFAULT_RANGES) -> np.ndarray:
    """(n, 28) gesture -> augmented copy (length may change, clipped to 20..224 frames)."""
    rng = np.random.default_rng(rng)
    sample = np.asarray(sample, dtype=np.float64)
    n = len(sample)
    if n < 2:
        raise ValueError(f"a gesture sample to augment needs >= 2 frames, got {n}")
    m = int(np.clip(round(n * rng.lognormal(0.0, ranges.speed)), MIN_FRAMES, MAX_FRAMES))
    u = np.linspace(0.0, 1.0, m)
    u = np.clip(u + rng.uniform(-ranges.warp, ranges.warp) * np.sin(np.pi * u), 0.0, 1.0)
    out = interp1d(np.linspace(0.0, 1.0, n), sample, axis=0)(u)
    start = out[0, ch.POSITION].copy()
    scale = rng.lognormal(0.0, ranges.amplitude) * rng.lognormal(0.0, ranges.amplitude / 2, 3)
    turn = _rot_z(rng.normal(0.0, ranges.yaw_deg)) @ _tilt(rng, ranges.motion_tilt_deg)
    out[:, ch.POSITION] = start + ((out[:, ch.POSITION] - start) * scale) @ turn.T
    out[:, ch.GLOVE] = _glove(out[:, ch.GLOVE], rng, ranges, 1)
    out[:, ch.PITCH] += rng.normal(0.0, ranges.tilt_deg)
    out[:, ch.ROLL] += rng.normal(0.0, ranges.tilt_deg)
    return out


def add_epenthesis(sample, rng, poses, ranges: AugmentationRanges = DEFAULT_RANGES) -> np.ndarray:
    """(n, 28) gesture -> the gesture with a transition in from a resting pose (probability
    ``lead_p``) and out to another (``trail_p``); a pose takes its glove, pitch and roll from a
    random row of ``poses`` (k, 28) and sits ``epenthesis_cm`` away, turned up to ``epenthesis_turn_deg``."""
    rng = np.random.default_rng(rng)
    sample = np.asarray(sample, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)

    def resting_pose(anchor):
        pose = anchor.copy()
        other = poses[rng.integers(len(poses))]
        pose[ch.GLOVE], pose[ch.PITCH], pose[ch.ROLL] = other[ch.GLOVE], other[ch.PITCH], other[ch.ROLL]
        direction = rng.normal(size=3)
        pose[ch.POSITION] += direction / (np.linalg.norm(direction) + 1e-12) * rng.uniform(*ranges.epenthesis_cm)
        pose[ch.YAW] += rng.uniform(-ranges.epenthesis_turn_deg, ranges.epenthesis_turn_deg)
        return pose

    def frames():
        return max(2, int(round(rng.uniform(*ranges.epenthesis_s) * HAND_RATE_HZ)))

    parts = [sample]
    if rng.random() < ranges.lead_p:
        rest = resting_pose(sample[0])
        parts.insert(0, np.vstack([rest, transition_frames(rest, sample[0], frames())]))
    if rng.random() < ranges.trail_p:
        rest = resting_pose(sample[-1])
        parts.append(np.vstack([transition_frames(sample[-1], rest, frames()), rest]))
    out = np.concatenate(parts)
    return out[:MAX_FRAMES_WITH_EPENTHESIS]


def expand_static(frames, y, copies: int, seed: int = 0, ranges: AugmentationRanges = DEFAULT_RANGES):
    """Training frames plus ``copies`` augmented copies -> (frames, labels)."""
    frames, y = np.asarray(frames, dtype=np.float64), np.asarray(y)
    rng = np.random.default_rng(seed)
    extra = [augment_static_frames(frames, rng, ranges) for _ in range(copies)]
    return np.concatenate([frames, *extra]), np.tile(y, copies + 1)


def expand_dynamic(samples, y, copies: int, seed: int = 0, ranges: AugmentationRanges = DEFAULT_RANGES):
    """Training samples plus ``copies`` augmented copies of each -> (list of samples, labels)."""
    samples, y = list(samples), np.asarray(y)
    rng = np.random.default_rng(seed)
    out = list(samples)
    poses = np.concatenate([np.asarray(s)[[0, -1]] for s in samples]) if samples else np.zeros((0, ch.N_CHANNELS))
    for _ in range(copies):
        out += [add_epenthesis(augment_dynamic_sample(s, rng, ranges), rng, poses, ranges) for s in samples]
    return out, np.tile(y, copies + 1)
