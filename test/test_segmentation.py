"""Segmentation core: motion measures, online/batch equivalence, reversals, dropouts, GA calibration.

The composed-stream tests run on UC2017 static gestures or, without the files, on the SYNTHETIC ones
(compose's fallback); the dynamic gestures and transitions are synthetic in both cases.
"""
import dataclasses

import numpy as np
import pytest

from gesture_hri import channels as ch
from gesture_hri.online.calibration import calibrate_segmentation, score_segmentation
from gesture_hri.online.motion import MotionDetector, MotionThresholds, raw_measures
from gesture_hri.online.offline import fuse_stream, scenario_variant
from gesture_hri.online.params_file import read_node_parameters
from gesture_hri.online.segmentation import (DYNAMIC_ABORT, DYNAMIC_END, DYNAMIC_NOISE, DYNAMIC_PAUSE, DYNAMIC_START,
                                             STATIC_SAMPLE, BlockExtent, SegmentationParams, Segmenter,
                                             segment_frames)
from gesture_hri.ros.graph import REPO
from gesture_hri.stream.compose import compose, minimum_jerk

PARAMS = SegmentationParams(thresholds=MotionThresholds(2.0, 400.0, 60.0, 5000.0), window=15,
                            min_dynamic_frames=4, min_static_frames=15, margin_frames=2)
MS = 10_000_000  # one frame at 100 Hz in ns



def synthetic_stream(seed=0, still=100, move=80, reverse=False):
    """Still hand, a minimum-jerk move of 20 cm (there and back if ``reverse``), still hand."""
    rng = np.random.default_rng(seed)
    tau = np.linspace(0, 1, move)
    path = 20 * minimum_jerk(tau)
    if reverse:
        half = move // 2
        path = np.r_[20 * minimum_jerk(np.linspace(0, 1, half)), 20 * (1 - minimum_jerk(np.linspace(0, 1, move - half)))]
    x = np.r_[np.zeros(still), path, np.full(still, path[-1])]
    frames = np.zeros((len(x), 28))
    frames[:, 0] = 90 + x
    frames[:, 6:] = 100
    frames += rng.normal(0, [0.05] * 6 + [1.0] * 22, frames.shape)
    truth = np.zeros(len(x), dtype=bool)
    truth[still:still + move] = True
    return np.arange(len(x)) * MS, frames, truth


def run_online(stamps, frames, params=PARAMS):
    seg = Segmenter(params)
    events = []
    for s, f in zip(stamps, frames):
        events.extend(seg.process(int(s), f).events)
    return seg, events


def gamma_from_events(stamps, events):
    gamma = np.zeros(len(stamps), dtype=bool)
    for e in events:
        if e.event == DYNAMIC_END:
            i = int(np.searchsorted(stamps, e.start_stamp_ns))
            gamma[i:i + e.length] = True
    return gamma


def test_measures_are_centred_and_detector_matches_batch():
    stamps, frames, _ = synthetic_stream()
    batch = raw_measures(frames, window=15)
    assert np.all(np.isnan(batch[:7])) and np.all(np.isnan(batch[-7:]))
    det = MotionDetector(MotionThresholds(1.0, 1.0, 1.0, 1.0), window=15)
    online = [det.update(f) for f in frames]
    assert all(m is None for m in online[:14])
    for i in range(14, len(frames)):  # the measure of frame i - 7
        np.testing.assert_allclose(online[i].ratios, batch[i - 7], rtol=1e-9)
    # a linear ramp of 1 cm per frame is 100 cm/s at 100 Hz, with zero acceleration
    ramp = np.zeros((15, 28))
    ramp[:, 1] = np.arange(15)
    m = raw_measures(ramp, window=15)[7]
    assert m[0] == pytest.approx(100.0) and m[1] == pytest.approx(0.0, abs=1e-6)


def test_one_block_with_events_in_order_and_static_sample_after_it():
    stamps, frames, truth = synthetic_stream()
    seg, events = run_online(stamps, frames)
    assert [e.event for e in events] == [DYNAMIC_START, DYNAMIC_END, STATIC_SAMPLE]
    start, end, sample = events
    assert start.segment_id == end.segment_id == sample.segment_id == 1
    first, last = int(start.start_stamp_ns // MS), int(end.start_stamp_ns // MS) + end.length - 1
    assert abs(first - 100) <= 10 and abs(last - 179) <= 10  # the move spans frames 100..179
    assert start.stamp_ns > start.start_stamp_ns  # detected with a lag, stamped back to the first frame
    np.testing.assert_array_equal(sample.frame, frames[last + 1])  # first still frame after the block
    gamma = gamma_from_events(stamps, events)
    assert np.mean(gamma == truth) > 0.93
    assert seg.counters["blocks"] == 1 and seg.counters["static_samples"] == 1


def test_static_sample_pose_change_is_the_glove_change_before_it():
    stamps, frames, _ = synthetic_stream(move=80)
    for change, averaged in ((0.0, 1), (30.0, 1), (30.0, 4)):
        params = dataclasses.replace(PARAMS, static_sample_frames=averaged)
        shaped = frames.copy()
        # the hand closes by ``change`` on one sensor over the last 20 frames of the movement (frames 160-179)
        shaped[160:, 9] += change * np.clip((np.arange(len(frames) - 160) + 1) / 20, 0, 1)
        _, events = run_online(stamps, shaped, params)
        (end,) = [e for e in events if e.event == DYNAMIC_END]
        (sample,) = [e for e in events if e.event == STATIC_SAMPLE]
        first = int(end.start_stamp_ns // MS) + end.length  # the sample's first frame: the first after the block
        np.testing.assert_allclose(sample.frame, shaped[first:first + averaged].mean(axis=0), atol=1e-6)  # angles: as such
        before = shaped[first - params.pose_change_frames, 6:]
        assert sample.pose_change == pytest.approx(np.max(np.abs(sample.frame[6:] - before)), rel=1e-6)
        assert (sample.pose_change > change - 5.0) if change else sample.pose_change < 5.0  # 1-unit noise
    with pytest.raises(ValueError, match="pose_change_frames"):
        SegmentationParams(pose_change_frames=0)


def test_an_averaged_static_sample_averages_yaw_and_roll_as_angles():
    stamps, frames, _ = synthetic_stream(move=80)
    params = dataclasses.replace(PARAMS, static_sample_frames=4)
    turned = frames.copy()
    turned[:, ch.ROLL] = np.where(np.arange(len(frames)) % 2, 179.5, -179.5)  # a hand rolled to +-180
    turned[:, ch.YAW] = np.where(np.arange(len(frames)) % 2, 10.0, 12.0)
    _, events = run_online(stamps, turned, params)
    (sample,) = [e for e in events if e.event == STATIC_SAMPLE]
    assert abs(sample.frame[ch.ROLL]) == pytest.approx(180.0)  # not 0, the arithmetic mean of +-179.5
    assert sample.frame[ch.YAW] == pytest.approx(11.0)
    turned[:, ch.YAW] += 360.0  # an unwrapped yaw (live fusion's) stays unwrapped
    _, events = run_online(stamps, turned, params)
    (sample,) = [e for e in events if e.event == STATIC_SAMPLE]
    assert sample.frame[ch.YAW] == pytest.approx(371.0)


def test_a_pause_at_the_first_still_frame_gives_the_blocks_length_before_its_end():
    for reverse in (False, True):
        stamps, frames, _ = synthetic_stream(reverse=reverse, move=100)
        seg, pauses, events = Segmenter(PARAMS), [], []
        for s, f in zip(stamps, frames):
            result = seg.process(int(s), f)
            pauses += [result.pause] if result.pause is not None else []
            events += [(e, len(pauses)) for e in result.events]
        (end, pauses_before_end), = [(e, n) for e, n in events if e.event == DYNAMIC_END]
        last = [p for p in pauses[:pauses_before_end]][-1]
        assert last.event == DYNAMIC_PAUSE and last.segment_id == end.segment_id
        assert last.length == end.length and last.start_stamp_ns == end.start_stamp_ns
        assert end.stamp_ns - last.stamp_ns == (PARAMS.min_static_frames - 1) * MS
        assert len(pauses) == pauses_before_end  # none once the block ended


def test_reversal_inside_a_gesture_does_not_split_it():
    stamps, frames, truth = synthetic_stream(reverse=True, move=100)
    _, events = run_online(stamps, frames)
    assert [e.event for e in events] == [DYNAMIC_START, DYNAMIC_END, STATIC_SAMPLE]
    short = SegmentationParams(thresholds=PARAMS.thresholds, window=15, min_dynamic_frames=4, min_static_frames=1)
    _, split = run_online(stamps, frames, short)  # without hysteresis the reversal splits it
    assert sum(e.event == DYNAMIC_START for e in split) >= 2


def test_online_blocks_equal_batch_segmentation():
    stamps, frames, _ = synthetic_stream(seed=3, reverse=True, move=120)
    frames = np.concatenate([frames, synthetic_stream(seed=4)[1]])
    stamps = np.arange(len(frames)) * MS
    _, events = run_online(stamps, frames)
    np.testing.assert_array_equal(gamma_from_events(stamps, events), segment_frames(frames, PARAMS))


def test_nan_burst_aborts_the_open_block_and_the_rest_of_the_move_opens_none():
    stamps, frames, _ = synthetic_stream()
    frames[140:150, :6] = np.nan  # tracker dropout in the middle of the move
    seg, events = run_online(stamps, frames)
    assert [e.event for e in events] == [DYNAMIC_START, DYNAMIC_ABORT, STATIC_SAMPLE]
    assert events[2].length == 0 and events[2].stamp_ns > 185 * MS  # the rest once the hand stopped
    assert 0.0 <= events[2].pose_change < 10.0  # from the frames kept since the dropout (the glove did not change)
    assert events[1].stamp_ns == 143 * MS  # the 4th invalid frame in a row (max_invalid_frames = 3)
    assert seg.counters["invalid_frames"] == 10 and seg.counters["aborted_blocks"] == 1
    # the segmenter is armed again after the hand was still: the next move is a block
    more = synthetic_stream(seed=1)[1]
    more[:, 0] += 20  # continues where the hand stopped
    for s, f in zip(np.arange(len(more)) * MS + stamps[-1] + MS, more):
        events.extend(seg.process(int(s), f).events)
    assert [e.event for e in events[3:]] == [DYNAMIC_START, DYNAMIC_END, STATIC_SAMPLE]


def test_short_tracker_gap_is_skipped():
    stamps, frames, _ = synthetic_stream()
    frames[140:143, :6] = np.nan
    seg, events = run_online(stamps, frames)
    assert [e.event for e in events] == [DYNAMIC_START, DYNAMIC_END, STATIC_SAMPLE]
    assert seg.counters["invalid_frames"] == 3 and seg.counters["aborted_blocks"] == 0


def test_parameters_are_validated_with_clear_errors():
    with pytest.raises(ValueError, match="position_velocity"):
        MotionThresholds(position_velocity=0.0)
    with pytest.raises(ValueError, match="odd"):
        MotionDetector(window=10)
    with pytest.raises(ValueError, match="margin_frames"):
        SegmentationParams(min_static_frames=4, margin_frames=2)
    with pytest.raises(ValueError, match=r"my.yaml: unknown parameter\(s\) \['treshold'\]"):
        SegmentationParams.from_dict({"treshold": 1}, "my.yaml")
    assert SegmentationParams.from_dict(PARAMS.as_dict()) == PARAMS


def test_calibration_improves_frame_accuracy(tmp_path):
    stream = compose(scenario_variant("short", seed=5))
    fused = fuse_stream(stream)
    bad = SegmentationParams(thresholds=MotionThresholds(30.0, 3000.0, 1000.0, 50000.0))
    before = score_segmentation(segment_frames(fused.frames, bad), stream.truth.phase).accuracy
    fitted, score = calibrate_segmentation([(fused.frames, stream.truth.phase)], bad, maxiter=8, popsize=6)
    assert score.accuracy > max(before + 0.1, 0.95)
    valid = np.all(np.isfinite(fused.frames), axis=1)  # the calibration scores the frames with tracker data
    assert not valid[0] and valid[1:].all()  # the first glove frame comes before the first tracker frame: stale
    assert score.accuracy == pytest.approx(
        score_segmentation(segment_frames(fused.frames, fitted)[valid], stream.truth.phase[valid]).accuracy)


@pytest.mark.parametrize("rest_s, floor", [(0.0, 0.98), ((0.3, 0.6), 0.965)])
def test_shipped_parameters_segment_unseen_subjects(rest_s, floor):
    """Without pauses after dynamic gestures (the paper's ~98 %); with them each adds two blurred boundaries."""
    params = SegmentationParams.from_dict(read_node_parameters(REPO / "params/segmentation.yaml", "segmentation"))
    transition = {"duration_s": [0.4, 0.8], "move_cm": [1.0, 5.0], "turn_deg": [0.0, 10.0], "home_pull": 0.5,
                  "rest_after_dynamic_s": rest_s}
    stream = compose(scenario_variant("default", subjects=[6, 7], dg_subjects=[105, 106], seed=21,
                                      transition=transition))
    fused = fuse_stream(stream)
    score = score_segmentation(segment_frames(fused.frames, params), stream.truth.phase)
    assert score.accuracy >= floor, score


def test_a_block_in_which_the_hand_neither_moved_nor_changed_shape_is_noise_and_gives_no_static_sample():
    """A still hand whose sensors glitch for a few frames (a glove burst crossing the thresholds): the block is
    aborted, no static sample follows, online and in batch alike; a movement of 1.5 cm is still a block."""
    rng = np.random.default_rng(4)
    frames = np.zeros((300, 28))
    frames[:, 0], frames[:, 6:] = 90.0, 100.0
    frames += rng.normal(0, [0.05] * 6 + [1.0] * 22, frames.shape)
    frames[150:156, 6:] += rng.choice([-3.0, 3.0], (6, 22))  # a burst of +-3 raw units: moving, but within 12
    stamps = np.arange(len(frames)) * MS
    params = dataclasses.replace(PARAMS, thresholds=MotionThresholds(2.0, 400.0, 40.0, 5000.0),
                                 noise_excursion_cm=0.6, noise_glove_change=12.0)
    seg, events = run_online(stamps, frames, params)
    kinds = [e.event for e in events]
    assert kinds == [DYNAMIC_START, DYNAMIC_NOISE], kinds
    first = int(np.searchsorted(stamps, events[0].start_stamp_ns))
    extent = BlockExtent.of(frames[first:first + events[1].length])
    assert extent.excursion_cm < 0.4 and extent.glove_change < 10.0  # well inside the limits (0.6 / 12)
    assert seg.counters["noise_blocks"] == 1 and seg.counters["static_samples"] == 0
    assert not segment_frames(frames, params).any()
    off = dataclasses.replace(params, noise_excursion_cm=0.0, noise_glove_change=0.0)  # the filter off: a block
    _, events = run_online(stamps, frames, off)
    assert [e.event for e in events] == [DYNAMIC_START, DYNAMIC_END, STATIC_SAMPLE]
    np.testing.assert_array_equal(gamma_from_events(stamps, events), segment_frames(frames, off))
    # a small real movement (1.5 cm, hand shape unchanged) is no noise
    moved = frames.copy()
    moved[140:200, 0] += 1.5 * minimum_jerk(np.linspace(0, 1, 60))
    moved[200:, 0] += 1.5
    _, events = run_online(stamps, moved, dataclasses.replace(params, thresholds=MotionThresholds(1.0, 400.0, 60.0,
                                                                                                   5000.0)))
    assert DYNAMIC_END in [e.event for e in events] and STATIC_SAMPLE in [e.event for e in events]
    with pytest.raises(ValueError, match="noise_excursion_cm"):
        dataclasses.replace(params, noise_excursion_cm=-1.0)
