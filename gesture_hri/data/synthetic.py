"""SYNTHETIC dynamic gestures (DG1-DG10) in the UC2017 DG10 layout.

The UC2017 dynamic recordings are not available here, so this module generates a
stand-in set from the gesture definitions in params/dg10_gestures.yaml: motions
defined in the user's local frame {L} (x forward, y left, z up) as waypoints
joined by minimum-jerk segments, rotated by the user's heading and placed at a
random world position; glove channels interpolated between real static-gesture
frames (SG classes named by each gesture). Every synthetic file says so
(``synthetic=1`` HDF5 attribute, DynamicSet.synthetic).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from gesture_hri import channels
from gesture_hri.data.locate import find_data_dir, static_file
from gesture_hri.data.uc2017 import DG_CLASS_NAMES, SG_CLASS_NAMES, DynamicSet, StaticSet, load_static
from gesture_hri.online.params_file import shipped_params_file
from gesture_hri.yaml_file import read_yaml

CONFIG_NAME = "dg10_gestures.yaml"
_INT8_MAX = 127


class GestureConfigError(ValueError):
    """The gesture definition file is missing a field or has a bad value."""


def params_file(name: str) -> Path:
    """params/<name> of the source tree, else of the install (share/gesture_hri/params)."""
    try:
        return shipped_params_file(name)
    except FileNotFoundError as exc:
        raise GestureConfigError(str(exc)) from None


def default_config_path() -> Path:
    """params/dg10_gestures.yaml of the source tree, else of the install (share/gesture_hri/params)."""
    return params_file(CONFIG_NAME)


def _require(mapping, key, where):
    if not isinstance(mapping, dict) or key not in mapping:
        raise GestureConfigError(f"{where}: missing field '{key}'")
    return mapping[key]


def _sg_class(name, where) -> int:
    if not isinstance(name, str) or name not in SG_CLASS_NAMES:
        raise GestureConfigError(f"{where}: '{name}' is not a static-gesture class (SG1..SG24)")
    return SG_CLASS_NAMES.index(name) + 1


def _validate(config: dict, source: str) -> dict:
    for key in ("rate_hz", "tracker_rate_hz", "frames", "subject", "world", "sample", "noise", "gestures"):
        _require(config, key, source)
    lo, hi = config["frames"]
    if not 1 <= lo <= hi:
        raise GestureConfigError(f"{source}: frames must be [min, max] with 1 <= min <= max, got {config['frames']}")
    gestures = config["gestures"]
    missing = [name for name in DG_CLASS_NAMES if name not in gestures]
    if missing:
        raise GestureConfigError(f"{source}: gestures: missing {', '.join(missing)}")
    for name in DG_CLASS_NAMES:
        g = gestures[name]
        where = f"{source}: gestures.{name}"
        if float(_require(g, "duration_s", where)) <= 0 or float(_require(g, "amplitude_cm", where)) < 0:
            raise GestureConfigError(f"{where}: duration_s must be > 0 and amplitude_cm >= 0")
        path = np.asarray(_require(g, "path", where), dtype=float)
        if path.ndim != 2 or path.shape[1] != 3 or len(path) == 0:
            raise GestureConfigError(f"{where}.path: expected a list of [x, y, z] waypoints, got shape {path.shape}")
        if "rotation_deg" in g and np.asarray(g["rotation_deg"], dtype=float).shape != path.shape:
            raise GestureConfigError(f"{where}.rotation_deg: needs one [yaw, pitch, roll] per path waypoint")
        hand = _require(g, "hand", where)
        _sg_class(_require(hand, "start", f"{where}.hand"), f"{where}.hand.start")
        _sg_class(_require(hand, "end", f"{where}.hand"), f"{where}.hand.end")
        change = hand.get("change", [0.0, 1.0])
        if len(change) != 2 or not 0.0 <= change[0] < change[1] <= 1.0:
            raise GestureConfigError(f"{where}.hand.change: expected [start, end] fractions with 0 <= start < end <= 1")
    return config


def load_gesture_config(path=None) -> dict:
    """Read and validate the gesture definitions (default: params/dg10_gestures.yaml)."""
    path = Path(path) if path is not None else default_config_path()
    config = read_yaml(path, GestureConfigError, "gesture definitions file")
    if not isinstance(config, dict):
        raise GestureConfigError(f"{path}: expected a mapping at the top level")
    return _validate(config, str(path))


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _piecewise_minimum_jerk(tau: np.ndarray, knots: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values (K+1, d) at knot times (K+1,) joined by minimum-jerk segments, evaluated at tau."""
    seg = np.clip(np.searchsorted(knots, tau, side="right") - 1, 0, len(knots) - 2)
    local = (tau - knots[seg]) / (knots[seg + 1] - knots[seg])
    s = minimum_jerk(local)[:, None]
    return values[seg] + s * (values[seg + 1] - values[seg])


class _Subject:
    """Per-subject traits: scales, motion style, glove calibration, tremor, posture."""

    def __init__(self, rng: np.random.Generator, cfg: dict, real_subject: int):
        s = cfg["subject"]
        self.real_subject = real_subject
        self.amplitude = float(np.exp(rng.normal(0.0, s["amplitude_log_sd"])))
        self.speed = float(np.exp(rng.normal(0.0, s["speed_log_sd"])))
        axis = rng.normal(size=3)
        tilt = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(rng.normal(0.0, s["style_rotation_deg"])))
        self.style = tilt.as_matrix() @ np.diag(1.0 + rng.normal(0.0, s["style_anisotropy_sd"], 3))
        self.glove_offset = rng.normal(0.0, s["glove_offset_sd"], channels.N_GLOVE)
        self.glove_gain = 1.0 + rng.normal(0.0, s["glove_gain_sd"], channels.N_GLOVE)
        self.tremor_cm = rng.uniform(*s["tremor_cm"])
        self.tremor_hz = rng.uniform(*s["tremor_hz"])
        self.pitch = rng.normal(*s["pitch_deg"])
        self.roll = rng.normal(*s["roll_deg"])
        self.yaw_offset = rng.normal(0.0, s["yaw_offset_sd_deg"])


def _tremor(rng, t: np.ndarray, amplitude: float, hz: float, dims: int) -> np.ndarray:
    """Two sinusoids per dimension near the subject's tremor frequency, random phases."""
    freqs = hz * rng.uniform(0.85, 1.15, (2, dims))
    phases = rng.uniform(0.0, 2 * np.pi, (2, dims))
    amps = amplitude * rng.uniform(0.3, 1.0, (2, dims))
    return np.einsum("kd,nkd->nd", amps, np.sin(2 * np.pi * freqs[None] * t[:, None, None] + phases[None]))


class _HandShapes:
    """Real SG glove frames by (real subject, class)."""

    def __init__(self, static_set: StaticSet):
        self.glove = static_set.frames[:, channels.GLOVE]
        self.labels = static_set.labels
        self.subjects = static_set.subjects

    def draw(self, rng, real_subject: int, sg_class: int) -> np.ndarray:
        idx = np.flatnonzero((self.subjects == real_subject) & (self.labels == sg_class))
        if idx.size == 0:
            idx = np.flatnonzero(self.labels == sg_class)
        if idx.size == 0:
            raise ValueError(f"the static set has no frame of class SG{sg_class} (needed by the gesture definitions)")
        return self.glove[rng.choice(idx)]


def _generate_sample(rng, cfg: dict, name: str, subject: _Subject, shapes: _HandShapes) -> np.ndarray:
    g = cfg["gestures"][name]
    smp, noise, world = cfg["sample"], cfg["noise"], cfg["world"]
    rate = float(cfg["rate_hz"])
    lo, hi = cfg["frames"]
    duration = g["duration_s"] * subject.speed * np.exp(rng.normal(0.0, smp["duration_log_sd"]))
    n = int(np.clip(round(duration * rate), lo, hi))

    # Movement epenthesis: the sample may start with the transition from the previous gesture's hand shape.
    lead = 0.0
    if rng.random() < smp["epenthesis_probability"]:
        lead = rng.uniform(*smp["epenthesis_fraction"])

    # Tracker runs at its own clock; each glove frame takes the nearest tracker frame.
    tracker_rate = float(cfg["tracker_rate_hz"])
    phase = rng.uniform(0.0, 1.0 / tracker_rate)
    t_glove = np.arange(n) / rate
    t_tracker = np.round((t_glove - phase) * tracker_rate) / tracker_rate + phase
    t_end = max((n - 1) / rate, 1e-9)
    tau_tracker = np.clip((t_tracker / t_end - lead) / (1.0 - lead), 0.0, 1.0)
    tau_glove = np.clip((t_glove / t_end - lead) / (1.0 - lead), 0.0, 1.0)

    # Local-frame path: waypoints scaled by the amplitude, jittered, bent by the subject's style.
    path = np.asarray(g["path"], dtype=float)
    amplitude = g["amplitude_cm"] * subject.amplitude * np.exp(rng.normal(0.0, smp["amplitude_log_sd"]))
    waypoints = np.vstack([np.zeros(3), path * amplitude])
    waypoints[1:] += rng.normal(0.0, smp["waypoint_jitter"] * amplitude, (len(path), 3))
    waypoints = waypoints @ subject.style.T
    weights = np.sqrt(np.linalg.norm(np.diff(waypoints, axis=0), axis=1) + 1e-6)
    weights *= np.clip(1.0 + rng.normal(0.0, smp["timing_jitter"], len(weights)), 0.3, None)
    knots = np.concatenate([[0.0], np.cumsum(weights) / weights.sum()])
    local = _piecewise_minimum_jerk(tau_tracker, knots, waypoints)
    rotations = np.vstack([np.zeros(3), np.asarray(g.get("rotation_deg", np.zeros_like(path)), dtype=float)])
    delta_angles = _piecewise_minimum_jerk(tau_tracker, knots, rotations)

    local += _tremor(rng, t_tracker, subject.tremor_cm, subject.tremor_hz, 3)
    heading = rng.uniform(*world["heading_deg"])
    origin = np.array([rng.uniform(*world["position_cm"][axis]) for axis in "xyz"])
    position = origin + local @ Rotation.from_euler("z", heading, degrees=True).as_matrix().T
    position += rng.normal(0.0, noise["position_cm"], position.shape)

    yaw = heading + subject.yaw_offset + rng.normal(0.0, smp["yaw_jitter_deg"]) + delta_angles[:, 0]
    pitch = subject.pitch + rng.normal(0.0, smp["pitch_jitter_deg"]) + delta_angles[:, 1]
    roll = subject.roll + rng.normal(0.0, smp["roll_jitter_deg"]) + delta_angles[:, 2]
    angles = np.column_stack([yaw, pitch, roll])
    angles += _tremor(rng, t_tracker, 3.0 * subject.tremor_cm, subject.tremor_hz, 3)
    angles += rng.normal(0.0, noise["angle_deg"], angles.shape)
    angles[:, 1] = np.clip(angles[:, 1], -89.9, 89.9)
    angles[:, [0, 2]] = (angles[:, [0, 2]] + 180.0) % 360.0 - 180.0

    # Glove: real SG frames of the start and end classes, minimum-jerk blend during the hand change.
    hand = g["hand"]
    start_class = SG_CLASS_NAMES.index(hand["start"]) + 1
    end_class = SG_CLASS_NAMES.index(hand["end"]) + 1
    g_start = shapes.draw(rng, subject.real_subject, start_class)
    g_end = shapes.draw(rng, subject.real_subject, end_class)
    c0, c1 = np.asarray(hand.get("change", [0.0, 1.0]), dtype=float) + rng.normal(0.0, smp["hand_change_jitter"], 2)
    c0, c1 = np.clip(c0, 0.0, 0.9), np.clip(c1, 0.0, 1.0)
    c1 = max(c1, c0 + 0.1)
    blend = rng.uniform(*smp["hand_change_reach"]) * minimum_jerk((tau_glove - c0) / (c1 - c0))[:, None]
    glove = g_start + blend * (g_end - g_start)
    if lead > 0.0:
        previous = cfg["gestures"][DG_CLASS_NAMES[rng.integers(len(DG_CLASS_NAMES))]]["hand"]["end"]
        g_prev = shapes.draw(rng, subject.real_subject, SG_CLASS_NAMES.index(previous) + 1)
        into = minimum_jerk(t_glove / t_end / lead)[:, None]
        glove = g_prev + into * (glove - g_prev)
    glove = glove * subject.glove_gain + subject.glove_offset
    glove += rng.normal(0.0, noise["glove"], glove.shape)
    glove = np.clip(np.round(glove), 0.0, 255.0)

    return np.hstack([position, angles, glove])


def _config_digest(config: dict) -> str:
    return hashlib.sha256(yaml.safe_dump(config, sort_keys=True).encode()).hexdigest()[:16]


def generate_dynamic(
    n_subjects: int = 6,
    reps_per_class: int = 22,
    seed: int = 0,
    config: dict | None = None,
    static_set: StaticSet | None = None,
    first_subject_id: int = 101,
) -> DynamicSet:
    """Generate a SYNTHETIC DG10 set: n_subjects x 10 classes x reps_per_class samples, seeded.

    Hand shapes are drawn from ``static_set`` (default: the UC2017 static euler file
    found by find_data_dir); each synthetic subject borrows the glove frames of one
    real subject. Subject k's samples depend only on (seed, k), not on n_subjects.
    """
    if n_subjects < 1 or reps_per_class < 1:
        raise ValueError("n_subjects and reps_per_class must be >= 1")
    if first_subject_id < 0 or first_subject_id + n_subjects - 1 > _INT8_MAX:
        raise ValueError(f"subject ids {first_subject_id}..{first_subject_id + n_subjects - 1} do not fit int8")
    config = load_gesture_config() if config is None else _validate(config, "config")
    if static_set is None:
        static_set = load_static(static_file(find_data_dir()))
    shapes = _HandShapes(static_set)
    real_subjects = np.unique(static_set.subjects)
    order = np.random.default_rng(np.random.SeedSequence([seed, 0])).permutation(real_subjects)

    samples, labels, subjects = [], [], []
    for k, child in enumerate(np.random.SeedSequence([seed, 1]).spawn(n_subjects)):
        rng = np.random.default_rng(child)
        subject = _Subject(rng, config, int(order[k % len(order)]))
        classes = rng.permutation(np.repeat(np.arange(1, len(DG_CLASS_NAMES) + 1), reps_per_class))
        for label in classes:
            samples.append(_generate_sample(rng, config, DG_CLASS_NAMES[label - 1], subject, shapes))
            labels.append(label)
            subjects.append(first_subject_id + k)
    shapes_from = Path(static_set.source).name if static_set.source else "a static set"
    description = (
        f"SYNTHETIC dynamic gestures (not UC2017 recordings) generated by gesture_hri.data.synthetic: "
        f"seed={seed}, subjects={n_subjects}, reps_per_class={reps_per_class}, "
        f"config sha256[:16]={_config_digest(config)}, hand shapes from {shapes_from}"
    )
    return DynamicSet(
        samples, np.asarray(labels, dtype=np.int64), np.asarray(subjects, dtype=np.int64),
        None, DG_CLASS_NAMES, synthetic=True, description=description,
    )
