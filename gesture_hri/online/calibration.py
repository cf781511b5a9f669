"""Calibration of the segmentation thresholds with a genetic (evolutionary) algorithm.

As in the paper, motion thresholds are fitted on calibration data with ground
truth: composed streams whose per-frame phase says whether the hand moves
(DYNAMIC and TRANSITION frames) or not (STATIC and IDLE). The fitness is the
frame-level accuracy of Γ (`segment_frames`, without its noise-block filter: the thresholds are fitted
on the moving flags and the debounce alone; noise blocks are rare and a few frames long) against that
truth. The optimiser is
``scipy.optimize.differential_evolution`` (an evolutionary algorithm: mutation,
crossover and selection over a population), over the log of the four thresholds
and the three integer lengths (debounce and margin).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import differential_evolution

from gesture_hri.online.motion import MEASURES, MotionThresholds, raw_measures
from gesture_hri.online.segmentation import SegmentationParams, valid_runs, moving_flags
from gesture_hri.stream.compose import DYNAMIC, TRANSITION

THRESHOLD_BOUNDS = {  # search ranges (units in motion.UNITS)
    "position_velocity": (0.3, 30.0),
    "position_acceleration": (10.0, 3000.0),
    "glove_velocity": (10.0, 1000.0),
    "glove_acceleration": (300.0, 50000.0),
}
DYNAMIC_FRAMES_BOUNDS = (1, 15)
STATIC_FRAMES_BOUNDS = (2, 40)
MARGIN_FRAMES_BOUNDS = (0, 12)


def truth_moving(phase) -> np.ndarray:
    """Frames where the hand moves by the ground truth: DYNAMIC or TRANSITION phases."""
    phase = np.asarray(phase)
    return (phase == DYNAMIC) | (phase == TRANSITION)


@dataclass(frozen=True)
class SegmentationScore:
    """Frame-level comparison of Γ with the ground truth."""

    accuracy: float
    over_segmentation: float  # fraction of all frames: moving by the truth, outside any block
    under_segmentation: float  # fraction of all frames: still by the truth, inside a block
    frames: int
    true_blocks: int
    detected_blocks: int

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def score_segmentation(gamma, phase) -> SegmentationScore:
    """Frame accuracy of Γ (n,) bool against the per-frame phases (n,), with over-/under-segmentation."""
    gamma, truth = np.asarray(gamma, dtype=bool), truth_moving(phase)
    if gamma.shape != truth.shape:
        raise ValueError(f"segmentation has {gamma.shape} frames, ground truth {truth.shape}")
    n = max(len(truth), 1)
    return SegmentationScore(float(np.mean(gamma == truth)) if len(truth) else 1.0,
                             float(np.sum(truth & ~gamma) / n), float(np.sum(~truth & gamma) / n),
                             len(truth), len(valid_runs(truth)), len(valid_runs(gamma)))


class _CalibrationSet:
    """Raw measures of the valid runs of every stream, computed once for a window length."""

    def __init__(self, streams, window: int, frame_rate_hz: float):
        self.runs = []  # (measures, truth phase) per valid run
        for frames, phase in streams:
            frames, phase = np.asarray(frames, dtype=np.float64), np.asarray(phase)
            if len(frames) != len(phase):
                raise ValueError(f"a calibration stream has {len(frames)} frames but {len(phase)} truth entries")
            valid = np.all(np.isfinite(frames), axis=1)
            for start, stop in valid_runs(valid):
                self.runs.append((raw_measures(frames[start:stop], window, frame_rate_hz), phase[start:stop]))
        if not self.runs:
            raise ValueError("no valid frames to calibrate on")
        self.frames = sum(len(p) for _, p in self.runs)

    def gamma(self, thresholds: np.ndarray, params: SegmentationParams):
        return [moving_flags(m, thresholds, params) for m, _ in self.runs]

    def accuracy(self, thresholds: np.ndarray, params: SegmentationParams) -> float:
        correct = sum(np.sum(g == truth_moving(p)) for g, (_, p) in zip(self.gamma(thresholds, params), self.runs))
        return correct / self.frames


def calibrate_segmentation(streams, base: SegmentationParams | None = None, *, seed: int = 0,
                           maxiter: int = 60, popsize: int = 12, workers: int = 1,
                           progress=None) -> tuple[SegmentationParams, SegmentationScore]:
    """Fit thresholds and debounce lengths on ``streams``: (frames (n, 28), phase (n,)) pairs.

    ``base`` gives the window, frame rate and static-sample length (kept). Returns
    the fitted parameters and their score on the calibration streams.
    """
    base = base or SegmentationParams()
    data = _CalibrationSet(streams, base.window, base.frame_rate_hz)
    log_bounds = [tuple(np.log(THRESHOLD_BOUNDS[name])) for name in MEASURES]
    bounds = log_bounds + [DYNAMIC_FRAMES_BOUNDS, STATIC_FRAMES_BOUNDS, MARGIN_FRAMES_BOUNDS]

    def params_of(x) -> SegmentationParams:
        thresholds = MotionThresholds(**dict(zip(MEASURES, np.exp(x[:4]).tolist())))
        margin = int(round(x[6]))
        m_static = max(int(round(x[5])), 2 * margin + 1, margin + base.static_sample_frames)
        return replace(base, thresholds=thresholds, min_dynamic_frames=int(round(x[4])), min_static_frames=m_static,
                       margin_frames=margin)

    def loss(x) -> float:
        p = params_of(x)
        return 1.0 - data.accuracy(p.thresholds.as_array(), p)

    callback = None
    if progress is not None:
        def callback(intermediate_result):
            progress(1.0 - float(intermediate_result.fun))

    result = differential_evolution(loss, bounds, integrality=[False] * 4 + [True] * 3, seed=seed,
                                    maxiter=maxiter, popsize=popsize, tol=1e-6, polish=False,
                                    workers=workers, updating="deferred" if workers != 1 else "immediate",
                                    callback=callback)
    fitted = params_of(result.x)
    gammas = data.gamma(fitted.thresholds.as_array(), fitted)
    score = score_segmentation(np.concatenate(gammas), np.concatenate([p for _, p in data.runs]))
    return fitted, score
