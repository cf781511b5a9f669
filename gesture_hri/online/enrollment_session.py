"""A guided enrolment session: the prompt schedule of a scenario, and the user's samples cut from a recording.

The schedule gives every gesture of the scenario a window on the session's clock
(nominal durations: the middle of each range, a dynamic gesture's nominal duration
from params/dg10_gestures.yaml). The live segmentation (`Segmenter`, offline over the
fused recording) finds the blocks; in time order each prompt takes the block of its
kind nearest to where it is expected (`match_prompts`), the expectation following the
user's drift (the offset of the previous match). A static prompt takes a static
sample whose stillness lasts at least half the hold. Blocks that match no prompt are listed
in the report, as are prompts that got no block; of them, the dynamic blocks whose wrist moved as far
as a training block must (`training_excursion_cm`: ``min_excursion_cm``, which the DG classifier scores live
from, or more) and that lie mostly outside every
dynamic prompt's window (`prompt_windows`: a missed, late or split gesture is no non-gesture)
are the user's own transitions and returns between the prompts, and become non-gesture
samples (`NON_GESTURE`): the DG models adapted to the user's gestures must go on telling them
from the user's movements in between. The other unmatched blocks are dropped.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gesture_hri.data.synthetic import load_gesture_config
from gesture_hri.data.uc2017 import DG_CLASS_NAMES, NON_GESTURE, SG_CLASS_NAMES, DynamicSet, StaticSet
from gesture_hri.online.dynamic_block import MIN_EXCURSION_CM, excursion_cm, training_excursion_cm
from gesture_hri.online.segmentation import (DYNAMIC_ABORT, DYNAMIC_END, DYNAMIC_NOISE, DYNAMIC_START, STATIC_SAMPLE,
                                             Segmenter)

NS = 1_000_000_000
MATCH_TOLERANCE_S = 1.5  # a block further than this from where its prompt is expected does not match
MIN_MATCHED_FRACTION = 0.75  # fewer matched prompts: the schedule does not fit the recording
ANCHOR_KEY = "gesture_hri.enrollment_anchor_ns"  # bag custom_data: session clock zero (sensor stamp, ns)
SCENARIO_KEY = "gesture_hri.enrollment_scenario"


class SessionError(ValueError):
    """The prompt schedule does not fit the recording; carries the quality report."""

    def __init__(self, message: str, report: dict):
        super().__init__(message)
        self.report = report


@dataclass(frozen=True)
class Prompt:
    """One prompted gesture: its window [start_s, end_s] on the session clock (a static hold, or a dynamic gesture)."""

    index: int
    kind: str  # "static" or "dynamic"
    label: str
    start_s: float
    end_s: float
    lead_s: float  # the transition before it (part of its dynamic block)


@dataclass(frozen=True)
class Block:
    """A block the segmentation found: a dynamic gesture's frames, or a static sample and its still time."""

    kind: str
    start_ns: int
    end_ns: int
    frames: np.ndarray  # dynamic: (n, 28); static: (1, 28), the static sample

    def time_s(self, anchor_ns: int) -> float:
        """The block's centre on the session clock (s)."""
        return ((self.start_ns + self.end_ns) / 2 - anchor_ns) / NS


def _mid(low_high) -> float:
    return 0.5 * (low_high[0] + low_high[1])


def prompt_schedule(scenario) -> tuple[list[Prompt], float]:
    """(prompts, total duration in s) of a `Scenario`, on the session clock (0 = start of the session)."""
    durations = {name: g["duration_s"] for name, g in load_gesture_config()["gestures"].items()}
    t, first, prompts = 0.0, True, []
    for item in scenario.items:
        if item.kind == "idle":
            t += _mid(item.duration_s)
            continue
        lead = 0.0 if first else _mid(scenario.transition.duration_s)
        t += lead
        length = _mid(item.duration_s) if item.kind == "static" else float(durations[item.label])
        prompts.append(Prompt(len(prompts), item.kind, item.label, t, t + length, lead))
        t += length
        if item.kind == "dynamic":
            t += _mid(scenario.transition.rest_after_dynamic_s)
        first = False
    return prompts, t


def find_blocks(stamps_ns, frames, params) -> tuple[list[Block], int]:
    """Dynamic blocks and static samples of fused frames, as the live segmentation cuts them; (blocks, aborted:
    blocks a tracker dropout interrupted)."""
    seg = Segmenter(params)
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    opened, samples, dynamic, aborted = {}, [], [], 0
    for stamp, frame in zip(stamps_ns, frames):
        for ev in seg.process(int(stamp), frame).events:
            if ev.event == DYNAMIC_START:
                opened[ev.segment_id] = ev.start_stamp_ns
            elif ev.event == DYNAMIC_ABORT:
                opened.pop(ev.segment_id, None)
                aborted += 1
            elif ev.event == DYNAMIC_NOISE:  # no movement: nothing to match
                opened.pop(ev.segment_id, None)
            elif ev.event == DYNAMIC_END and ev.segment_id in opened:
                first = int(np.searchsorted(stamps_ns, opened.pop(ev.segment_id)))
                block = frames[first:first + ev.length]
                if len(block) >= 2 and np.all(np.isfinite(block)):
                    dynamic.append(Block("dynamic", int(stamps_ns[first]), int(stamps_ns[first + len(block) - 1]),
                                         np.array(block)))
            elif ev.event == STATIC_SAMPLE and ev.frame is not None and np.all(np.isfinite(ev.frame)):
                still = params.min_static_frames - params.margin_frames + seg.delay  # frames back to the first still one
                start = int(stamps_ns[max(0, int(np.searchsorted(stamps_ns, ev.stamp_ns)) - still)])
                samples.append([start, ev.frame])
    # a static sample's stillness lasts until the next dynamic block starts (or the recording ends)
    starts = np.array(sorted(b.start_ns for b in dynamic), dtype=np.int64)
    static = []
    for start, frame in samples:
        later = starts[starts > start]
        end = int(later[0]) if len(later) else int(stamps_ns[-1])
        static.append(Block("static", start, end, frame[None, :]))
    return sorted(dynamic + static, key=lambda b: b.start_ns), aborted


def match_prompts(prompts: list[Prompt], blocks: list[Block], anchor_ns: int,
                  tolerance_s: float = MATCH_TOLERANCE_S) -> dict[int, int]:
    """{prompt index: block index}, in time order, each prompt taking the nearest block of its kind.

    A dynamic prompt compares its window's centre (transition included) with a block's
    centre; a static prompt its hold's start with the times within the block's stillness
    where half the hold still fits.
    """
    offset, last, matches = 0.0, -1, {}
    for p in prompts:
        if p.kind == "dynamic":
            nominal = 0.5 * (p.start_s - p.lead_s + p.end_s)
        else:
            nominal = p.start_s
        expected = nominal + offset
        best, best_d, best_t = None, tolerance_s, None
        for j in range(last + 1, len(blocks)):
            b = blocks[j]
            start = (b.start_ns - anchor_ns) / NS
            if start - expected > tolerance_s:
                break  # blocks are in start order: the rest are later still
            if b.kind != p.kind:
                continue
            if p.kind == "dynamic":
                t = b.time_s(anchor_ns)
            else:
                latest = (b.end_ns - anchor_ns) / NS - 0.5 * (p.end_s - p.start_s)
                if latest < start:
                    continue  # too short a stillness for this hold
                t = min(max(expected, start), latest)
            if abs(t - expected) <= best_d:
                best, best_d, best_t = j, abs(t - expected), t
        if best is not None:
            matches[p.index] = best
            offset = best_t - nominal
            last = best
    return matches


def prompt_windows(prompts: list[Prompt], matches: dict[int, int], blocks: list[Block], anchor_ns: int) -> list:
    """[start_s, end_s] of every dynamic prompt (transition into it included) on the session clock, shifted by the
    user's drift: the offset of the latest matched prompt before it (as `match_prompts` follows it)."""
    offset, windows = 0.0, []
    for p in prompts:
        if p.index in matches:
            b = blocks[matches[p.index]]
            offset = (b.time_s(anchor_ns) - 0.5 * (p.start_s - p.lead_s + p.end_s) if p.kind == "dynamic"
                      else max((b.start_ns - anchor_ns) / NS, p.start_s + offset) - p.start_s)
        if p.kind == "dynamic":
            windows.append((p.start_s - p.lead_s + offset, p.end_s + offset))
    return windows


def _inside(block: Block, windows, anchor_ns: int) -> bool:
    """Whether at least half of ``block`` lies within one of ``windows``."""
    start, end = (block.start_ns - anchor_ns) / NS, (block.end_ns - anchor_ns) / NS
    length = max(end - start, 1e-9)
    return any(min(end, w1) - max(start, w0) >= 0.5 * length for w0, w1 in windows)


def session_samples(stamps_ns, frames, scenario, params, anchor_ns: int | None = None,
                    recording_s: float | None = None,
                    non_gesture_excursion_cm: float | None = training_excursion_cm(MIN_EXCURSION_CM),
                    ) -> tuple[StaticSet | None, DynamicSet | None, dict]:
    """The user's labelled samples cut from a recorded guided session, and the quality report.

    ``non_gesture_excursion_cm``: unmatched dynamic blocks that moved this far become non-gesture samples (None:
    none; the default: as far as a segmented training block must move, `training_excursion_cm`).

    Raises SessionError (with the report) when the schedule does not fit the recording:
    the recording much shorter or longer than the schedule, or too few prompts matched.
    """
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    anchor_ns = int(stamps_ns[0]) if anchor_ns is None else int(anchor_ns)
    recording_s = (int(stamps_ns[-1]) - anchor_ns) / NS if recording_s is None else recording_s
    prompts, schedule_s = prompt_schedule(scenario)
    blocks, aborted = find_blocks(stamps_ns, frames, params)
    matches = match_prompts(prompts, blocks, anchor_ns)
    used = set(matches.values())
    report = {
        "scenario": scenario.source, "schedule_s": round(schedule_s, 3), "recording_s": round(recording_s, 3),
        "prompts": len(prompts), "matched": len(matches), "blocks": len(blocks), "aborted_blocks": aborted,
        "matches": [{"prompt": i, "label": prompts[i].label, "expected_s": round(prompts[i].start_s, 3),
                     "block_start_s": round((blocks[j].start_ns - anchor_ns) / NS, 3)} for i, j in matches.items()],
        "missed_prompts": [{**asdict(p), "start_s": round(p.start_s, 3), "end_s": round(p.end_s, 3)}
                           for p in prompts if p.index not in matches],
        "unmatched_blocks": [{"kind": b.kind, "start_s": round((b.start_ns - anchor_ns) / NS, 3),
                              "end_s": round((b.end_ns - anchor_ns) / NS, 3)}
                             for j, b in enumerate(blocks) if j not in used],
    }
    if not 0.8 * schedule_s <= recording_s <= 1.5 * schedule_s + 10.0:
        raise SessionError(f"the recording lasts {recording_s:.1f} s, the prompt schedule {schedule_s:.1f} s: "
                           f"they do not belong together", report)
    if len(matches) < MIN_MATCHED_FRACTION * len(prompts):
        raise SessionError(f"only {len(matches)} of {len(prompts)} prompts matched a segmented block "
                           f"(at least {MIN_MATCHED_FRACTION:.0%} needed)", report)
    static = [(prompts[i].label, blocks[j].frames[0]) for i, j in matches.items() if prompts[i].kind == "static"]
    dynamic = [(prompts[i].label, blocks[j].frames) for i, j in matches.items() if prompts[i].kind == "dynamic"]
    non_gestures = []
    if non_gesture_excursion_cm is not None:  # the user's transitions and returns: their non-gesture blocks
        windows = prompt_windows(prompts, matches, blocks, anchor_ns)
        non_gestures = [j for j, b in enumerate(blocks) if j not in used and b.kind == "dynamic"
                        and excursion_cm(b.frames) >= non_gesture_excursion_cm and not _inside(b, windows, anchor_ns)]
        dynamic += [(NON_GESTURE, blocks[j].frames) for j in non_gestures]
    for entry, j in zip(report["unmatched_blocks"], [j for j in range(len(blocks)) if j not in used]):
        entry["non_gesture"] = j in non_gestures
    report["non_gesture_samples"] = len(non_gestures)
    static_set = dynamic_set = None
    if static:
        static_set = StaticSet(np.array([f for _, f in static]),
                               np.array([SG_CLASS_NAMES.index(lab) + 1 for lab, _ in static], dtype=np.int64),
                               np.zeros(len(static), dtype=np.int64), None)
    if dynamic:
        names = DG_CLASS_NAMES + (NON_GESTURE,)
        dynamic_set = DynamicSet([f for _, f in dynamic],
                                 np.array([names.index(lab) + 1 for lab, _ in dynamic], dtype=np.int64),
                                 np.zeros(len(dynamic), dtype=np.int64), None, class_names=names)
    return static_set, dynamic_set, report


def summary_lines(report: dict) -> list[str]:
    """A few printable lines of a quality report."""
    lines = [f"session: {report['matched']} of {report['prompts']} prompts matched "
             f"({report['blocks']} blocks segmented, {len(report['unmatched_blocks'])} unmatched, of them "
             f"{report.get('non_gesture_samples', 0)} non-gesture samples; {report['aborted_blocks']} aborted); "
             f"recording {report['recording_s']:.1f} s, "
             f"schedule {report['schedule_s']:.1f} s"]
    if report["missed_prompts"]:
        lines.append("  missed prompts: " + ", ".join(f"#{p['index']} {p['label']} at {p['start_s']:.1f} s"
                                                       for p in report["missed_prompts"]))
    if report["unmatched_blocks"]:
        lines.append("  unmatched blocks: " + ", ".join(f"{b['kind']} {b['start_s']:.1f}-{b['end_s']:.1f} s"
                                                         + (" (non-gesture)" if b.get("non_gesture") else "")
                                                       for b in report["unmatched_blocks"][:20])
                     + (" ..." if len(report["unmatched_blocks"]) > 20 else ""))
    return lines
