"""SYNTHETIC static gestures (SG1-SG24) in the UC2017 static layout, without any real data.

The stand-in for machines without the UC2017 SG24 files. Each class is a designed
hand pose in params/sg24_synthetic.yaml (finger flexions, thumb, spread, wrist,
pitch, roll); a linear model of the 22 glove bend sensors turns a pose into raw
0-255 readings. Synthetic subjects differ in how they form the poses, in glove fit
(per-sensor gain and offset) and in their habitual pitch, roll and heading; samples
add pose jitter, orientation jitter, a tracker position and sensor noise. Every set
says so (``StaticSet.synthetic``, ``StaticSet.description``).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import yaml

from gesture_hri import channels
from gesture_hri.data.synthetic import GestureConfigError, params_file
from gesture_hri.data.uc2017 import SG_CLASS_NAMES, StaticSet
from gesture_hri.yaml_file import read_yaml

CONFIG_NAME = "sg24_synthetic.yaml"
FINGERS = ("index", "middle", "ring", "little")
GAPS = ("index_middle", "middle_ring", "ring_little")
POSE_DOFS = (
    ("thumb_mcp", "thumb_ip", "thumb_abduction")
    + tuple(f"{f}_{j}" for f in FINGERS for j in ("mcp", "pip", "dip"))
    + tuple(f"abduction_{g}" for g in GAPS)
    + ("arch", "wrist_flexion", "wrist_deviation")
)
"""Every pose degree of freedom a glove sensor can read (all in [0, 1])."""


def default_config_path() -> Path:
    """params/sg24_synthetic.yaml of the source tree, else of the install (share/gesture_hri/params)."""
    return params_file(CONFIG_NAME)


def _fraction(value, where) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise GestureConfigError(f"{where}: expected a number in [0, 1], got {value!r}") from None
    if not 0.0 <= value <= 1.0:
        raise GestureConfigError(f"{where}: {value} is outside [0, 1]")
    return value


def _fractions(value, n, where) -> list[float]:
    """One number (repeated n times) or a list of n numbers, each in [0, 1]."""
    values = value if isinstance(value, list) else [value] * n
    if len(values) != n:
        raise GestureConfigError(f"{where}: expected one number or a list of {n}, got {value!r}")
    return [_fraction(v, f"{where}[{k}]") for k, v in enumerate(values)]


def _number(mapping, key, where) -> float:
    if not isinstance(mapping, dict) or key not in mapping:
        raise GestureConfigError(f"{where}: missing field '{key}'")
    try:
        return float(mapping[key])
    except (TypeError, ValueError):
        raise GestureConfigError(f"{where}.{key}: expected a number, got {mapping[key]!r}") from None


def _range(value, where, ordered: bool = True) -> list[float]:
    """A [low, high] pair of numbers (low <= high unless not ``ordered``)."""
    try:
        pair = [float(v) for v in value]
    except (TypeError, ValueError):
        pair = []
    if len(pair) != 2 or (ordered and pair[0] > pair[1]):
        raise GestureConfigError(f"{where}: expected [low, high], got {value!r}")
    return pair


def _section(config, key, where) -> dict:
    value = config.get(key) if isinstance(config, dict) else None
    if not isinstance(value, dict):
        raise GestureConfigError(f"{where}: missing section '{key}' (a mapping)")
    return value


def _class_pose(cls: dict, dip_coupling: float, where: str) -> dict:
    """The pose DOFs of one class definition."""
    if not isinstance(cls, dict):
        raise GestureConfigError(f"{where}: expected a mapping")
    for key in ("thumb", *FINGERS, "spread", "pitch_deg", "roll_deg"):
        if key not in cls:
            raise GestureConfigError(f"{where}: missing field '{key}'")
    pose = dict(zip(("thumb_mcp", "thumb_ip", "thumb_abduction"), _fractions(cls["thumb"], 3, f"{where}.thumb")))
    for finger in FINGERS:
        mcp, pip = _fractions(cls[finger], 2, f"{where}.{finger}")
        pose.update({f"{finger}_mcp": mcp, f"{finger}_pip": pip, f"{finger}_dip": dip_coupling * pip})
    pose.update(zip((f"abduction_{g}" for g in GAPS), _fractions(cls["spread"], 3, f"{where}.spread")))
    wrist = _fractions(cls.get("wrist", [0.5, 0.5]), 2, f"{where}.wrist")
    pose.update(wrist_flexion=wrist[0], wrist_deviation=wrist[1])
    default_arch = 0.5 * (pose["ring_mcp"] + pose["little_mcp"])
    pose["arch"] = _fraction(cls.get("arch", default_arch), f"{where}.arch")
    return pose


def _validate(config: dict, source: str) -> dict:
    """Check the definitions and add the derived '_poses' (24, D), '_orientation' (24, 2), '_sensors'."""
    glove = _section(config, "glove", source)
    for key in ("subject", "sample", "noise", "classes"):
        _section(config, key, source)
    dip = _fraction(_number(glove, "dip_coupling", f"{source}: glove"), f"{source}: glove.dip_coupling")
    _number(glove, "abduction_flex_coupling", f"{source}: glove")
    sensors = glove.get("sensors")
    if not isinstance(sensors, list) or len(sensors) != channels.N_GLOVE:
        raise GestureConfigError(f"{source}: glove.sensors: expected {channels.N_GLOVE} entries (g1..g22)")
    dof_index, raw = [], []
    for k, sensor in enumerate(sensors):
        where = f"{source}: glove.sensors[{k}]"
        if not isinstance(sensor, dict) or sensor.get("dof") not in POSE_DOFS:
            raise GestureConfigError(f"{where}: 'dof' must be one of {', '.join(POSE_DOFS)}")
        values = _range(sensor.get("raw"), f"{where}.raw", ordered=False)
        if not all(0.0 <= v <= 255.0 for v in values):
            raise GestureConfigError(f"{where}.raw: readings must lie within 0..255, got {values}")
        dof_index.append(POSE_DOFS.index(sensor["dof"]))
        raw.append(values)
    for key in ("pose_offset_sd", "glove_offset_sd", "glove_gain_sd", "pitch_offset_sd_deg", "roll_offset_sd_deg"):
        _number(config["subject"], key, f"{source}: subject")
    for key in ("pose_sd", "pitch_sd_deg", "roll_sd_deg", "yaw_sd_deg"):
        _number(config["sample"], key, f"{source}: sample")
    _number(config["noise"], "glove", f"{source}: noise")
    _range(config["subject"].get("heading_deg"), f"{source}: subject.heading_deg")
    position = config["sample"].get("position_cm")
    for axis in "xyz":
        _range(position.get(axis) if isinstance(position, dict) else None, f"{source}: sample.position_cm.{axis}")
    classes = config["classes"]
    missing = [name for name in SG_CLASS_NAMES if name not in classes]
    if missing:
        raise GestureConfigError(f"{source}: classes: missing {', '.join(missing)}")
    poses, orientation = [], []
    for name in SG_CLASS_NAMES:
        where = f"{source}: classes.{name}"
        pose = _class_pose(classes[name], dip, where)
        poses.append([pose[d] for d in POSE_DOFS])
        orientation.append([_number(classes[name], "pitch_deg", where), _number(classes[name], "roll_deg", where)])
    config = dict(config)
    config["_poses"] = np.array(poses)
    config["_orientation"] = np.array(orientation)
    config["_sensors"] = (np.array(dof_index), np.array(raw))
    return config


def load_static_config(path=None) -> dict:
    """Read and validate the static-gesture definitions (default: params/sg24_synthetic.yaml)."""
    path = Path(path) if path is not None else default_config_path()
    config = read_yaml(path, GestureConfigError, "static-gesture definitions file")
    if not isinstance(config, dict):
        raise GestureConfigError(f"{path}: expected a mapping at the top level")
    return _validate(config, str(path))


def _checked(config) -> dict:
    if config is None:
        return load_static_config()
    return config if "_poses" in config else _validate(config, "config")


def _abduction_with_flex(poses: np.ndarray, coupling: float) -> np.ndarray:
    """Abduction DOFs plus the bend a gap sensor sees when its two fingers flex differently."""
    out = poses.copy()
    for k, gap in enumerate(GAPS):
        a, b = gap.split("_")
        da, db = POSE_DOFS.index(f"{a}_mcp"), POSE_DOFS.index(f"{b}_mcp")
        out[..., POSE_DOFS.index(f"abduction_{gap}")] += coupling * np.abs(poses[..., da] - poses[..., db])
    return np.clip(out, 0.0, 1.0)


def glove_readings(poses: np.ndarray, config=None) -> np.ndarray:
    """Noise-free raw glove readings (..., 22) of pose DOF arrays (..., len(POSE_DOFS))."""
    config = _checked(config)
    dof_index, raw = config["_sensors"]
    dofs = _abduction_with_flex(np.asarray(poses, dtype=float), float(config["glove"]["abduction_flex_coupling"]))
    return raw[:, 0] + dofs[..., dof_index] * (raw[:, 1] - raw[:, 0])


def glove_prototypes(config=None) -> np.ndarray:
    """(24, 22) raw glove readings of the class poses SG1..SG24, as defined (no subject, no noise)."""
    config = _checked(config)
    return glove_readings(config["_poses"], config)


def _config_digest(config: dict) -> str:
    plain = {k: v for k, v in config.items() if not k.startswith("_")}
    return hashlib.sha256(yaml.safe_dump(plain, sort_keys=True).encode()).hexdigest()[:16]


def _subject_frames(rng, config: dict, reps_per_class: int) -> tuple[np.ndarray, np.ndarray]:
    """(24 * reps, 28) frames and their labels for one synthetic subject, in a shuffled order."""
    subj, smp = config["subject"], config["sample"]
    poses, orientation = config["_poses"], config["_orientation"]
    n_dofs = len(POSE_DOFS)
    pose_offset = rng.normal(0.0, subj["pose_offset_sd"], n_dofs)
    glove_offset = rng.normal(0.0, subj["glove_offset_sd"], channels.N_GLOVE)
    glove_gain = 1.0 + rng.normal(0.0, subj["glove_gain_sd"], channels.N_GLOVE)
    pitch_offset = rng.normal(0.0, subj["pitch_offset_sd_deg"])
    roll_offset = rng.normal(0.0, subj["roll_offset_sd_deg"])
    heading = rng.uniform(*subj["heading_deg"])

    labels = rng.permutation(np.repeat(np.arange(1, len(SG_CLASS_NAMES) + 1), reps_per_class))
    n = len(labels)
    pose = np.clip(poses[labels - 1] + pose_offset + rng.normal(0.0, smp["pose_sd"], (n, n_dofs)), 0.0, 1.0)
    glove = glove_readings(pose, config) * glove_gain + glove_offset
    glove += rng.normal(0.0, config["noise"]["glove"], glove.shape)
    glove = np.clip(np.round(glove), 0.0, 255.0)

    frames = np.zeros((n, channels.N_CHANNELS))
    frames[:, channels.GLOVE] = glove
    frames[:, channels.POSITION] = np.column_stack(
        [rng.uniform(*smp["position_cm"][axis], n) for axis in "xyz"])
    frames[:, channels.YAW] = heading + rng.normal(0.0, smp["yaw_sd_deg"], n)
    frames[:, channels.PITCH] = orientation[labels - 1, 0] + pitch_offset + rng.normal(0.0, smp["pitch_sd_deg"], n)
    frames[:, channels.ROLL] = orientation[labels - 1, 1] + roll_offset + rng.normal(0.0, smp["roll_sd_deg"], n)
    frames[:, channels.PITCH] = np.clip(frames[:, channels.PITCH], -89.9, 89.9)
    angles = [channels.YAW, channels.ROLL]
    frames[:, angles] = (frames[:, angles] + 180.0) % 360.0 - 180.0
    return frames, labels


def generate_static(
    n_subjects: int = 7,
    reps_per_class: int = 12,
    seed: int = 0,
    config: dict | None = None,
    first_subject_id: int = 201,
) -> StaticSet:
    """Generate a SYNTHETIC SG24 set: n_subjects x 24 classes x reps_per_class frames, seeded.

    Subject ids are ``first_subject_id``.. (201.. by default, apart from the real
    UC2017 ids 1-8 and the synthetic DG ids 101..). Subject k's samples depend only
    on (seed, k), not on n_subjects.
    """
    if n_subjects < 1 or reps_per_class < 1:
        raise ValueError("n_subjects and reps_per_class must be >= 1")
    config = _checked(config)
    frames, labels, subjects = [], [], []
    for k, child in enumerate(np.random.SeedSequence([seed, 2]).spawn(n_subjects)):
        f, y = _subject_frames(np.random.default_rng(child), config, reps_per_class)
        frames.append(f)
        labels.append(y)
        subjects.append(np.full(len(y), first_subject_id + k, dtype=np.int64))
    description = (
        f"SYNTHETIC static gestures (not UC2017 recordings) generated by gesture_hri.data.synthetic_static: "
        f"seed={seed}, subjects={n_subjects}, reps_per_class={reps_per_class}, "
        f"config sha256[:16]={_config_digest(config)}"
    )
    return StaticSet(
        np.concatenate(frames), np.concatenate(labels).astype(np.int64), np.concatenate(subjects),
        None, SG_CLASS_NAMES, synthetic=True, description=description,
    )
