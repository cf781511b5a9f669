"""Training samples as the live segmentation cuts them out of composed streams of the training subjects.

Streams of the training subjects are composed (`gesture_hri.stream.compose`), fused as
the fusion node does (`fuse_stream`) and run through the live pipeline
(`OnlineRecognizer`: the same `Segmenter`, the same `DynamicBlockClassifier` ring
buffer and ``min_excursion_cm`` rule) with stand-in models that record what the real
ones would be given: the frames the online model is stepped with, the block the full
model classifies, and each static sample. Each dynamic block is labelled by its
overlap with the composer's per-frame ground truth (`scoring.block_truth`, as the
stream scorer does): the dynamic gesture it covers or `NON_GESTURE` (a transition
between static gestures, the return after a dynamic gesture, a small adjustment);
ambiguous blocks (a gesture split in two, two gestures merged) are left out, and so are the
blocks that moved less than `training_excursion_cm` (8 cm: the smallest blocks the live
classifier scores, mostly small adjustments, made the models call users' gestures
non-gestures; docs/online.md "Transition rejection"). A static sample takes the static
gesture that its frames are held in (or, at the end of a transition, move into);
samples taken in idle pauses (the end pose after a dynamic gesture) are left out.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from joblib import Parallel, delayed

from gesture_hri.data.uc2017 import NON_GESTURE, DynamicSet, StaticSet
from gesture_hri.online.decision import DecisionParams
from gesture_hri.online.dynamic_block import (BUFFER_FRAMES, MIN_EXCURSION_CM, MOTION_CROP, excursion_cm,
                                             shipped_block_settings, training_excursion_cm)
from gesture_hri.online.offline import fuse_stream, scenario_variant
from gesture_hri.online.params_file import read_node_parameters, shipped_params_file
from gesture_hri.online.pipeline import OnlineRecognizer
from gesture_hri.online.scoring import stream_blocks
from gesture_hri.online.segmentation import DYNAMIC_END, DYNAMIC_START, STATIC_SAMPLE, SegmentationParams
from gesture_hri.stream.compose import DYNAMIC, IDLE, STATIC, compose

STREAM_SEED_BASE = 7000  # training streams' seeds: far from the benchmark's (31-36) and calibration's (10-14)
# 24 streams: the rotating pairs cover each of the 12 synthetic training performers in 4 streams
# (4 streams covered 5 of them); measured against 4 / 12 / 48 in docs/recognition.md.
DEFAULT_STREAMS = 24
DEFAULT_SCENARIO = "default"
# Transition moves (cm) of the training streams, in turn: the scenario's own, and wider ones, which
# give most of the non-gesture blocks that move `training_excursion_cm` (returns, larger adjustments).
TRANSITION_MOVES_CM = (None, (3.0, 15.0))


@dataclass(frozen=True)
class LiveSettings:
    """The segmentation and dynamic-block settings of the live graph that cut the samples."""

    segmentation: SegmentationParams
    buffer_frames: int = BUFFER_FRAMES
    min_excursion_cm: float = MIN_EXCURSION_CM
    motion_crop: bool = MOTION_CROP  # the full model is given the block's motion span (as the node gives it)

    @classmethod
    def shipped(cls) -> "LiveSettings":
        """params/segmentation.yaml and params/dg_classifier.yaml."""
        seg_path = shipped_params_file("segmentation.yaml")
        seg = SegmentationParams.from_dict(read_node_parameters(seg_path, "segmentation"), str(seg_path))
        block = shipped_block_settings()
        return cls(seg, block["buffer_frames"], block["min_excursion_cm"], block["motion_crop"])


@dataclass
class SegmentedSamples:
    """Samples cut from training streams; dynamic labels index ``dynamic_class_names`` from 1."""

    online: list = field(default_factory=list)  # per block: (n, 28) frames the online model is stepped with
    full: list = field(default_factory=list)  # per block: (n, 28) frames the full model classifies
    dynamic_labels: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    static_frames: np.ndarray = field(default_factory=lambda: np.zeros((0, 28)))
    static_labels: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    dynamic_class_names: tuple = ()
    streams: list = field(default_factory=list)  # provenance: one dict per stream
    skipped_blocks: int = 0  # ambiguous blocks left out
    unscored_blocks: int = 0  # blocks under min_excursion_cm (never classified live), left out (8 cm before 2026-12-25)
    small_blocks: int = 0  # blocks classified live that moved less than `training_excursion_cm`, left out
    skipped_static: int = 0  # static samples outside static gestures (idle), left out

    @property
    def ng_label(self) -> int:
        return self.dynamic_class_names.index(NON_GESTURE) + 1

    def counts(self) -> dict:
        dg = int(np.sum(self.dynamic_labels != self.ng_label)) if len(self.dynamic_labels) else 0
        return {"n_streams": len(self.streams), "dg_blocks": dg, "ng_blocks": len(self.dynamic_labels) - dg,
                "static_samples": len(self.static_labels), "skipped_blocks": self.skipped_blocks,
                "unscored_blocks": self.unscored_blocks, "small_blocks": self.small_blocks,
                "skipped_static": self.skipped_static}

    def provenance(self) -> dict:
        """What to record in the models' metadata."""
        return {**self.counts(), "streams": self.streams}


@dataclass(frozen=True)
class CutBlock:
    """A dynamic block as the live graph cut it, with its ground truth."""

    online: np.ndarray  # (n, 28): the frames the online model was stepped with
    full: np.ndarray | None  # (length, 28): the frames the full model classifies; None under min_excursion_cm
    label: int | None  # 1-based in the dynamic class names (NG included); None when ambiguous
    start_stamp_ns: int
    length: int


@dataclass(frozen=True)
class CutStaticSample:
    """A static sample as the segmentation took it, with its ground truth."""

    frame: np.ndarray  # (28,)
    label: int | None  # 1-based in the static class names; None outside static gestures
    stamp_ns: int  # the frame that completed it


class _RecordingModels:
    """Stands in for `DeployedModels` in `OnlineRecognizer`: records what the models are given.

    Its scores are uniform, so the decision rule (thresholds 1, no early commits) decides nothing.
    """

    def __init__(self, static_class_names, dynamic_class_names):
        self.static_class_names = tuple(static_class_names)
        self.dynamic_class_names = tuple(dynamic_class_names)
        self.stepped: list[list] = []  # per started block: the frames given to dynamic_step
        self.full: dict[int, np.ndarray] = {}  # started-block number -> the sample given to classify_full
        self.static: list[np.ndarray] = []  # each static sample, in event order

    def classify_static(self, frame):
        self.static.append(np.array(frame, dtype=np.float64))
        return np.full(len(self.static_class_names), 1.0 / len(self.static_class_names))

    def dynamic_start(self):
        self.stepped.append([])
        return self.stepped[-1]

    def dynamic_step(self, state, frame):
        state.append(np.array(frame, dtype=np.float64))
        return self._uniform()

    def classify_full(self, sample, lead_crops=(0,)):
        self.full[len(self.stepped) - 1] = np.array(sample, dtype=np.float64)
        return self._uniform()

    def _uniform(self):
        return np.full(len(self.dynamic_class_names), 1.0 / len(self.dynamic_class_names))


_NO_DECISIONS = DecisionParams(tau_static=1.0, tau_dynamic=1.0, tau_early=1.0, early_commit=False)


def training_scenarios(static_subjects, dynamic_subjects, n_streams: int = DEFAULT_STREAMS, seed: int = 0,
                       scenario=DEFAULT_SCENARIO) -> list[dict]:
    """Scenario dicts of ``n_streams`` streams: subject pairs rotating over the given training subjects.

    ``scenario``: a shipped name, a file or a dict, whose subjects and seed are replaced.
    Stream k: static subjects (s_k, s_k+1), DG subjects (d_k, d_k+1) (indices modulo the
    lists), seed ``STREAM_SEED_BASE + 100 * seed + k``, transition moves
    ``TRANSITION_MOVES_CM[k % 2]`` (None: the scenario's).
    """
    static_subjects, dynamic_subjects = sorted(map(int, static_subjects)), sorted(map(int, dynamic_subjects))
    out = []
    for k in range(n_streams):
        pair = [static_subjects[k % len(static_subjects)], static_subjects[(k + 1) % len(static_subjects)]]
        dg = [dynamic_subjects[k % len(dynamic_subjects)], dynamic_subjects[(k + 1) % len(dynamic_subjects)]]
        if pair[0] == pair[1]:
            pair, dg = pair[:1], dg[:1]
        spec = dict(scenario) if isinstance(scenario, dict) else scenario_variant(scenario)
        spec.update(subjects=pair, dg_subjects=dg, seed=STREAM_SEED_BASE + 100 * seed + k)
        move = TRANSITION_MOVES_CM[k % len(TRANSITION_MOVES_CM)]
        if move is not None:
            spec["transition"] = {**spec.get("transition", {}), "move_cm": list(move)}
        out.append(spec)
    return out


def static_sample_label(phase, label, frames: slice, lookahead: int, static_class_names) -> int | None:
    """Label of a static sample averaged over ``frames``; None unless its frames hold or move into one SG.

    Frames in a dynamic gesture or an idle pause (the end pose after a dynamic gesture)
    give None; transition frames count as the static gesture held right after them
    (within ``lookahead`` frames).
    """
    ph = phase[frames]
    if np.any((ph == DYNAMIC) | (ph == IDLE)):
        return None
    after = slice(frames.start, frames.stop + lookahead)
    held = {str(x) for x in label[after][phase[after] == STATIC]}
    if len(held) != 1:
        return None
    return static_class_names.index(held.pop()) + 1


def cut_stream(stream, settings: LiveSettings, static_class_names, dynamic_class_names):
    """Run the live pipeline over ``stream``: ([CutBlock], [CutStaticSample]) with ground-truth labels."""
    fused = fuse_stream(stream)
    rec = _RecordingModels(static_class_names, dynamic_class_names)
    run = OnlineRecognizer(rec, settings.segmentation, _NO_DECISIONS, settings.buffer_frames,
                           settings.min_excursion_cm, online_weight=0.0, motion_crop=settings.motion_crop).run(
        fused.stamps_ns, fused.frames)
    truth_of = np.clip(np.searchsorted(stream.glove_stamps, fused.stamps_ns), 0, len(stream.glove_stamps) - 1)
    phase, label = stream.truth.phase[truth_of], stream.truth.label[truth_of]
    block_names = iter(stream_blocks(run.events, fused.stamps_ns, stream.glove_stamps, stream.truth))
    index_of = {int(s): i for i, s in enumerate(fused.stamps_ns)}
    seg = settings.segmentation
    started, blocks, statics = -1, [], []
    for event in run.events:
        if event.event == DYNAMIC_START:
            started += 1
        elif event.event == DYNAMIC_END:
            name = next(block_names)[1]
            lab = None if name is None else dynamic_class_names.index(name) + 1
            blocks.append(CutBlock(np.stack(rec.stepped[started]), rec.full.get(started), lab, event.start_stamp_ns,
                                   event.length))
        elif event.event == STATIC_SAMPLE:
            # the sample: the first static_sample_frames still frames after the block and its margin
            newest = index_of[event.stamp_ns] - seg.window // 2
            first = newest - seg.min_static_frames + seg.margin_frames + 1
            frames = slice(first, first + seg.static_sample_frames)
            lab = static_sample_label(phase, label, frames, seg.min_static_frames, static_class_names)
            statics.append(CutStaticSample(rec.static[len(statics)], lab, event.stamp_ns))
    return blocks, statics


def _compose_and_cut(spec, static_set, dynamic_set, settings, names):
    stream = compose(spec, static_set=static_set, dynamic_set=dynamic_set)
    return (stream.duration_s, *cut_stream(stream, settings, static_set.class_names, names))


def segmented_samples(static_set: StaticSet, dynamic_set: DynamicSet, n_streams: int = DEFAULT_STREAMS,
                      seed: int = 0, settings: LiveSettings | None = None,
                      scenario=DEFAULT_SCENARIO, n_jobs: int = 2) -> SegmentedSamples:
    """Samples cut by the live segmentation from ``n_streams`` composed streams of these sets' subjects.

    Pass only training data: the streams draw every gesture from ``static_set`` and
    ``dynamic_set``. Deterministic for given data, ``seed`` and settings; streams are
    cut in ``n_jobs`` processes.
    """
    settings = settings or LiveSettings.shipped()
    min_moved = training_excursion_cm(settings.min_excursion_cm)
    names = tuple(dynamic_set.class_names) + (NON_GESTURE,)
    out = SegmentedSamples(dynamic_class_names=names)
    online, full, dyn_labels, st_frames, st_labels = [], [], [], [], []
    specs = training_scenarios(np.unique(static_set.subjects), np.unique(dynamic_set.subjects), n_streams, seed,
                               scenario)
    cut = Parallel(n_jobs=min(n_jobs, len(specs)))(
        delayed(_compose_and_cut)(spec, static_set, dynamic_set, settings, names) for spec in specs)
    for spec, (duration_s, blocks, statics) in zip(specs, cut):
        for b in blocks:
            if b.full is None:
                out.unscored_blocks += 1
            elif excursion_cm(b.online) < min_moved:
                out.small_blocks += 1
            elif b.label is None:
                out.skipped_blocks += 1
            else:
                online.append(b.online)
                full.append(b.full)
                dyn_labels.append(b.label)
        for sample in statics:
            if sample.label is None:
                out.skipped_static += 1
            else:
                st_frames.append(sample.frame)
                st_labels.append(sample.label)
        out.streams.append({"scenario": spec["name"], "seed": spec["seed"], "subjects": spec["subjects"],
                            "dg_subjects": spec["dg_subjects"],
                            "transition_move_cm": spec.get("transition", {}).get("move_cm"),
                            "duration_s": round(duration_s, 1)})
    out.online, out.full = online, full
    out.dynamic_labels = np.asarray(dyn_labels, dtype=np.int64)
    out.static_frames = np.asarray(st_frames, dtype=np.float64).reshape(-1, 28)
    out.static_labels = np.asarray(st_labels, dtype=np.int64)
    return out
