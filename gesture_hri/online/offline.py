"""Offline counterparts of the live graph's inputs: fused frames of a composed stream."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gesture_hri.fusion import DEFAULT_POLICY, FrameFusion
from gesture_hri.stream.scenario import Scenario, ScenarioError, scenario_path
from gesture_hri.yaml_file import read_yaml


@dataclass
class FusedStream:
    """The fused hand frames of a stream, one per glove frame, in stamp order."""

    stamps_ns: np.ndarray  # (n,) int64
    frames: np.ndarray  # (n, 28); tracker channels NaN where stale
    stale: np.ndarray  # (n,) bool

    def __len__(self) -> int:
        return len(self.stamps_ns)


def fuse_stream(stream, stale_timeout_s: float = 0.05, max_wait_s: float = 0.012,
                policy: str = DEFAULT_POLICY) -> FusedStream:
    """Fuse a `ComposedStream` as the fusion node does at real time.

    Messages are fed in stamp order with arrival time = sensor stamp (no transport delay).
    """
    glove_stamps = np.asarray(stream.glove_stamps, dtype=np.int64)
    tracker_stamps = np.asarray(stream.tracker_stamps, dtype=np.int64)
    fusion = FrameFusion(stale_timeout_s=stale_timeout_s, max_wait_s=max_wait_s, policy=policy)
    order = np.argsort(np.r_[glove_stamps, tracker_stamps], kind="stable")
    n_glove = len(glove_stamps)
    fused = []
    for k in order:
        if k < n_glove:
            stamp = int(glove_stamps[k])
            fusion.add_glove(stamp, stream.glove[k], arrival_ns=stamp)
        else:
            stamp = int(tracker_stamps[k - n_glove])
            fusion.add_tracker(stamp, stream.tracker[k - n_glove])
        fused.extend(fusion.release(stamp))
    fused.extend(fusion.flush())
    return FusedStream(np.array([f.stamp_ns for f in fused], dtype=np.int64),
                       np.array([f.channels for f in fused]).reshape(-1, 28),
                       np.array([f.tracker_stale for f in fused], dtype=bool))


def scenario_variant(scenario, **overrides) -> dict:
    """A scenario (name or file) as a dict with top-level fields replaced; a None value removes the field."""
    path = scenario_path(scenario)
    data = read_yaml(path, ScenarioError, "scenario file")
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: scenario: expected a mapping, got {type(data).__name__}")
    for key, value in overrides.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


def load_variant(scenario, **overrides) -> Scenario:
    """`scenario_variant` validated as a Scenario; its errors name the file and the overrides."""
    return Scenario.from_dict(scenario_variant(scenario, **overrides),
                              source=f"{scenario_path(scenario)} (with {overrides})")
