"""Composer: sensor clocks, ground-truth alignment, gesture fidelity, bag round trip, scenario validation."""
import numpy as np
import pytest

from gesture_hri import channels
from gesture_hri.stream.compose import (
    DYNAMIC, IDLE, STATIC, TRANSITION, compose, load_gesture_data, minimum_jerk, place_dynamic, transition_frames,
)
from gesture_hri.stream.conversions import unwrap_degrees, wrap_degrees
from gesture_hri.stream.scenario import ScenarioError, available_scenarios, load_scenario
from gesture_hri.stream.stream_bag import read_stream_bag, write_stream_bag

MS = 1_000_000


@pytest.fixture(scope="module")
def data():
    """UC2017 static gestures, or the SYNTHETIC ones without the files (the composer's own fallback)."""
    return load_gesture_data()


@pytest.fixture(scope="module")
def short(data):
    static_set, dynamic_set, source = data
    return compose("short", static_set=static_set, dynamic_set=dynamic_set, dynamic_source=source)


def compose_dict(scenario: dict, data):
    static_set, dynamic_set, source = data
    return compose(scenario, static_set=static_set, dynamic_set=dynamic_set, dynamic_source=source)


def base_scenario(**overrides) -> dict:
    scenario = {"name": "t", "subjects": [3], "seed": 0, "sequence": [{"static": "SG1", "hold_s": 1.0}]}
    scenario.update(overrides)
    return scenario


def local_frame(frames):
    """The paper's transform Psi: position and yaw relative to the first frame, rotated by its yaw."""
    yaw = np.radians(unwrap_degrees(frames[:, channels.YAW]))
    c, s = np.cos(yaw[0]), np.sin(yaw[0])
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    p = (frames[:, channels.POSITION] - frames[0, channels.POSITION]) @ rz
    return np.column_stack([p, np.degrees(yaw - yaw[0]), unwrap_degrees(frames[:, [channels.PITCH, channels.ROLL]])])


def rate(stamps) -> float:
    return (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / 1e9)


def test_shipped_scenarios_parse():
    assert {"default", "short"} <= set(available_scenarios())
    for name in ("default", "short"):
        scenario = load_scenario(name)
        assert scenario.name == name
        assert any(i.kind == "static" for i in scenario.items) and any(i.kind == "dynamic" for i in scenario.items)


def test_short_scenario_length_and_contents(short):
    assert 20.0 <= short.duration_s <= 30.0
    assert [e.label for e in short.events] == list(load_scenario("short").gesture_labels)
    assert short.dynamic_source
    assert short.glove.shape == (len(short.glove_stamps), channels.N_GLOVE)
    assert short.tracker.shape == (len(short.tracker_stamps), channels.N_TRACKER)


def test_minute_of_stream_rates_jitter_monotonic(data):
    stream = compose_dict(base_scenario(
        glove={"rate_hz": 100, "jitter_ms": 1.0}, tracker={"rate_hz": 120, "jitter_ms": 1.0, "clock_offset_ms": 3.0},
        sequence=[{"static": "SG1", "hold_s": 30.0}, {"static": "SG2", "hold_s": 30.0}]), data)
    assert stream.duration_s >= 60.0
    start_ns = load_scenario(base_scenario()).start_time_ns
    for stamps, nominal, offset_s in ((stream.glove_stamps, 100.0, 0.0), (stream.tracker_stamps, 120.0, 0.003)):
        assert abs(rate(stamps) - nominal) < 1.0
        assert np.all(np.diff(stamps) > 0)
        k = np.arange(len(stamps))
        grid = start_ns + np.round((offset_s + k / nominal) * 1e9).astype(np.int64)
        deviation = stamps - grid  # jitter around the clock's own nominal grid: bounded, no drift
        assert np.abs(deviation).max() <= 1 * MS + 1
        assert np.std(deviation) > 0.3 * MS
        slope = np.polyfit(k, (stamps - stamps[0]).astype(float), 1)[0]
        assert slope == pytest.approx(1e9 / nominal, rel=1e-4)
    assert stream.tracker_stamps[0] - stream.glove_stamps[0] == pytest.approx(3 * MS, abs=2 * MS)


def test_ground_truth_lines_up_with_events(short):
    t, stamps = short.truth, short.glove_stamps
    assert len(t) == len(stamps)
    assert set(np.unique(t.phase)) == {IDLE, STATIC, DYNAMIC, TRANSITION}
    for e in short.events:
        inside = (stamps >= e.start_stamp + 5 * MS) & (stamps <= e.end_stamp - 5 * MS)
        assert inside.sum() > 10
        assert np.all(t.phase[inside] == (STATIC if e.kind == "static" else DYNAMIC))
        assert np.all(t.label[inside] == e.label)
        assert np.all(t.gesture_index[inside] == e.index)
        assert np.all(t.subject[inside] == str(e.subject))
        labelled = stamps[t.gesture_index == e.index]
        assert labelled.min() >= e.start_stamp - 5 * MS and labelled.max() <= e.end_stamp + 5 * MS
        if e.kind == "dynamic":
            completion = t.completion[t.gesture_index == e.index]
            assert completion[0] < 0.05 and completion[-1] > 0.95 and np.all(np.diff(completion) > 0)
    none = t.gesture_index == -1
    assert np.all(np.isin(t.phase[none], [IDLE, TRANSITION])) and np.all(t.label[none] == "")
    assert np.all(t.completion[t.phase != DYNAMIC] == 0)
    events = sorted(short.events, key=lambda e: e.start_stamp)
    assert all(a.end_stamp < b.start_stamp for a, b in zip(events, events[1:]))


def test_static_hold_is_the_chosen_frame_up_to_noise(short, data):
    static_set = data[0]
    for e in (e for e in short.events if e.kind == "static"):
        frame = static_set.frames[e.sample]
        assert static_set.class_names[static_set.labels[e.sample] - 1] == e.label
        assert static_set.subjects[e.sample] == e.subject
        hold = (short.glove_stamps >= e.start_stamp) & (short.glove_stamps <= e.end_stamp)
        residual = short.glove[hold] - frame[channels.GLOVE]
        assert np.abs(residual.mean(axis=0)).max() < 1.0
        assert residual.std() < 2.0 and np.abs(residual).max() < 8.0
        # Some other sample of another class differs far more than the noise.
        other = static_set.frames[static_set.labels != static_set.labels[e.sample]][0]
        assert np.abs(short.glove[hold] - other[channels.GLOVE]).mean() > 5.0
        held = (short.tracker_stamps >= e.start_stamp) & (short.tracker_stamps <= e.end_stamp)
        assert np.abs(short.tracker[held, channels.PITCH] - frame[channels.PITCH]).max() < 1.5
        roll_error = wrap_degrees(short.tracker[held, channels.ROLL] - frame[channels.ROLL])
        assert np.abs(roll_error).max() < 1.5


def test_dynamic_frames_are_the_placed_sample(short, data):
    dynamic_set = data[1]
    for e in (e for e in short.events if e.kind == "dynamic"):
        sample = dynamic_set.samples[e.sample]
        assert dynamic_set.class_names[dynamic_set.labels[e.sample] - 1] == e.label
        assert dynamic_set.subjects[e.sample] == e.source_subject == short.subject_map[e.subject]
        first = int(np.searchsorted(short.hand_stamps, e.start_stamp))
        anchor = short.hand[first]
        placed = place_dynamic(sample, anchor[channels.POSITION], anchor[channels.YAW])
        in_stream = short.hand[first:first + len(sample)]
        np.testing.assert_allclose(in_stream[:, channels.GLOVE], sample[:, channels.GLOVE])
        np.testing.assert_allclose(local_frame(in_stream), local_frame(sample), atol=1e-6)
        sample_t = e.start_stamp + np.arange(len(sample)) * 10 * MS
        assert sample_t[-1] == e.end_stamp
        on = (short.glove_stamps >= e.start_stamp) & (short.glove_stamps <= e.end_stamp)
        expected = np.column_stack([np.interp(short.glove_stamps[on], sample_t, placed[:, c]) for c in
                                    range(6, 28)])
        assert np.abs(short.glove[on] - expected).mean() < 2.0
        on = (short.tracker_stamps >= e.start_stamp) & (short.tracker_stamps <= e.end_stamp)
        for c in range(3):
            expected = np.interp(short.tracker_stamps[on], sample_t, placed[:, c])
            assert np.abs(short.tracker[on, c] - expected).max() < 0.6
        expected_yaw = np.interp(short.tracker_stamps[on], sample_t, placed[:, channels.YAW])
        assert np.abs(wrap_degrees(short.tracker[on, channels.YAW] - expected_yaw)).max() < 1.5


def test_hand_signal_is_continuous(short):
    hand = short.hand
    step = np.abs(np.diff(hand, axis=0))
    assert step[:, channels.POSITION].max() < 3.0  # cm per 10 ms
    assert step[:, channels.ORIENTATION].max() < 20.0  # deg per 10 ms, after unwrapping
    assert step[:, channels.GLOVE].max() < 40.0
    assert np.all(short.tracker[:, [3, 5]] >= -180) and np.all(short.tracker[:, [3, 5]] < 180)
    assert np.all((short.glove >= 0) & (short.glove <= 255)) and np.all(short.glove == np.round(short.glove))


def test_place_dynamic_inverts_the_local_frame():
    rng = np.random.default_rng(3)
    sample = np.cumsum(rng.normal(size=(50, 28)), axis=0)
    sample[:, channels.YAW] = 170.0 + np.linspace(0, 30, 50)  # crosses +180
    sample[:, channels.YAW] = wrap_degrees(sample[:, channels.YAW])
    placed = place_dynamic(sample, [10.0, -5.0, 2.0], -45.0)
    np.testing.assert_allclose(placed[0, channels.POSITION], [10.0, -5.0, 2.0])
    assert placed[0, channels.YAW] == pytest.approx(-45.0)

    np.testing.assert_allclose(local_frame(placed), local_frame(sample), atol=1e-9)
    np.testing.assert_array_equal(placed[:, channels.GLOVE], sample[:, channels.GLOVE])


def test_transition_is_minimum_jerk_and_short_way():
    assert minimum_jerk(0.0) == 0 and minimum_jerk(1.0) == 1 and minimum_jerk(0.5) == pytest.approx(0.5)
    start, end = np.zeros(28), np.zeros(28)
    start[channels.YAW], end[channels.YAW] = 170.0, -170.0
    end[channels.GLOVE] = 100.0
    frames = transition_frames(start, end, 49)
    assert len(frames) == 49
    yaw = frames[:, channels.YAW]
    assert np.all(np.diff(yaw) > 0) and yaw.max() < 190.0  # through 180, not through 0
    glove = frames[:, 6]
    assert np.all(np.diff(glove) > 0) and 0 < glove[0] < 1.0 and 99.0 < glove[-1] < 100
    velocity = np.diff(np.r_[0.0, glove, 100.0])
    assert velocity[0] < 0.1 * velocity.max() and velocity[-1] < 0.1 * velocity.max()


def test_deterministic_and_seeded(data):
    scenario = base_scenario(sequence=[{"static": "SG1", "hold_s": 0.5}, {"dynamic": "DG2"}])
    a, b = compose_dict(scenario, data), compose_dict(scenario, data)
    np.testing.assert_array_equal(a.glove, b.glove)
    np.testing.assert_array_equal(a.tracker_stamps, b.tracker_stamps)
    c = compose_dict(dict(scenario, seed=1), data)
    assert len(c.glove) != len(a.glove) or not np.array_equal(c.glove, a.glove)


def test_bag_round_trip_of_composed_stream(short, tmp_path):
    counts = write_stream_bag(short, tmp_path / "bag")
    assert counts == {"/glove/raw": len(short.glove_stamps), "/tracker/pose": len(short.tracker_stamps),
                      "/ground_truth": len(short.glove_stamps)}
    back = read_stream_bag(tmp_path / "bag")
    np.testing.assert_array_equal(back.glove_stamps, short.glove_stamps)
    np.testing.assert_array_equal(back.glove, short.glove)
    np.testing.assert_array_equal(back.tracker_stamps, short.tracker_stamps)
    np.testing.assert_allclose(back.tracker[:, :3], short.tracker[:, :3], atol=1e-9)
    np.testing.assert_allclose(wrap_degrees(back.tracker[:, 3:] - short.tracker[:, 3:]), 0.0, atol=1e-7)
    for name in ("phase", "label", "gesture_index", "completion", "subject"):
        np.testing.assert_array_equal(getattr(back.truth, name), getattr(short.truth, name))
    assert back.events == short.events
    assert back.name == "short" and back.dynamic_source == short.dynamic_source


def test_bag_stamps_and_units(short, tmp_path):
    from gesture_hri.stream.bag import read_messages

    write_stream_bag(short, tmp_path / "bag")
    poses = [m for m in read_messages(tmp_path / "bag", topics=["/tracker/pose"])][:5]
    for k, m in enumerate(poses):
        stamp = m.message.header.stamp
        assert m.timestamp == stamp.sec * 10**9 + stamp.nanosec == short.tracker_stamps[k]
        assert m.message.header.frame_id == "tracker_base"
        assert m.message.pose.position.x == pytest.approx(short.tracker[k, 0] / 100.0)


def test_cli_compose_writes_a_bag(tmp_path, capsys):
    from gesture_hri.cli.main import main
    from gesture_hri.stream.bag import bag_info

    assert main(["compose", "--scenario", "short", "--out", str(tmp_path / "bag")]) == 0
    out = capsys.readouterr().out
    assert "stream 'short'" in out and "dynamic gestures from" in out
    info = bag_info(tmp_path / "bag")
    assert set(info["topics"]) == {"/glove/raw", "/tracker/pose", "/ground_truth"}
    assert main(["compose", "--scenario", "no_such_scenario"]) == 2


def test_cli_compose_overwrite_replaces_only_a_bag_it_wrote(tmp_path, capsys):
    from gesture_hri.cli.main import main
    from gesture_hri.stream.bag import bag_info

    out = tmp_path / "bag"
    assert main(["compose", "--scenario", "short", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["compose", "--scenario", "short", "--out", str(out)]) == 1
    refused = capsys.readouterr()
    assert "exists already" in refused.err and refused.out == ""  # refused before composing (no summary)
    first = bag_info(out)
    assert main(["compose", "--scenario", "short", "--out", str(out), "--overwrite"]) == 0
    assert bag_info(out)["topics"] == first["topics"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]  # no temporary sibling left
    # a directory holding a bag-like metadata.yaml and .mcap among other files is not ours: refused, untouched
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    for name, text in {"metadata.yaml": "rosbag2_bagfile_information: {version: 9}\n", "data.mcap": "x",
                       "notes.txt": "precious"}.items():
        (foreign / name).write_text(text)
    capsys.readouterr()
    assert main(["compose", "--scenario", "short", "--out", str(foreign), "--overwrite"]) == 1
    err = capsys.readouterr().err
    assert "is not a rosbag2 bag written by gesture_hri (holds data.mcap, metadata.yaml, notes.txt)" in err
    assert sorted(p.name for p in foreign.iterdir()) == ["data.mcap", "metadata.yaml", "notes.txt"]
    assert (foreign / "notes.txt").read_text() == "precious"


@pytest.mark.parametrize("change, message", [
    (lambda s: s["sequence"].append({"static": "SG25", "hold_s": 1}),
     r"sequence\[1\]\.static: unknown gesture label 'SG25'"),
    (lambda s: s["sequence"].append({"dynamic": "DG11"}), r"unknown gesture label 'DG11'"),
    (lambda s: s["sequence"].append({"static": "DG1", "hold_s": 1}), r"unknown gesture label 'DG1'"),
    (lambda s: s["sequence"].append({"static": "SG2", "hold_s": -1}), r"sequence\[1\]\.hold_s: must be >= 0"),
    (lambda s: s["sequence"].append({"idle": [2, 1]}), r"sequence\[1\]\.idle: low 2.0 > high 1.0"),
    (lambda s: s["sequence"].append({"static": "SG2"}), r"sequence\[1\]: missing key hold_s"),
    (lambda s: s["sequence"].append({"statik": "SG2"}), r"needs exactly one of static, dynamic, idle, repeat"),
    (lambda s: s["sequence"].append({"repeat": 0, "items": [{"dynamic": "DG1"}]}), r"repeat: must be >= 1"),
    (lambda s: s["sequence"].append({"dynamic": "DG1", "subject": 5}), r"subject: 5 is not one of"),
    (lambda s: s.pop("sequence"), r"missing key\(s\) \['sequence'\]"),
    (lambda s: s.pop("name"), r"missing key\(s\) \['name'\]"),
    (lambda s: s.update(subjects=[]), r"subjects: expected a non-empty list"),
    (lambda s: s.update(noise={"glove_sd": 1}), r"noise: unknown key\(s\) \['glove_sd'\]"),
    (lambda s: s.update(noise={"glove_std": -1}), r"noise.glove_std: must be >= 0"),
    (lambda s: s.update(transition={"duration_s": -0.5}), r"transition.duration_s: must be >= 0"),
    (lambda s: s.update(glove={"rate_hz": 100, "jitter_ms": 6}), r"glove.jitter_ms: 6.0 ms must be below half"),
    (lambda s: s.update(tracker={"rate_hz": 0}), r"tracker.rate_hz: must be > 0"),
    (lambda s: s.update(start={"time_s": 1e10}), r"start.time_s: must be <= 2000000000"),
    (lambda s: s.update(sequence=[{"idle": 1}]), r"sequence: holds no static or dynamic gesture"),
    (lambda s: s["sequence"].append({"repeat": 10**6, "items": [{"dynamic": "DG1"}]}),
     r"sequence\[1\]\.repeat: 1000000 x 1 items is more than the limit of 20000"),
    (lambda s: s["sequence"].append({"repeat": 300, "items": [{"repeat": 300, "items": [{"dynamic": "DG1"}]}]}),
     r"sequence\[1\]\.repeat: 300 x 300 items is more than the limit"),
    (lambda s: s["sequence"].append({"static": "SG2", "hold_s": 10**6}),
     r"sequence: its holds, idle pauses and transitions alone can last 100000\d s, above the limit of 7200 s"),
    (lambda s: s["sequence"].append({"repeat": 5000, "items": [{"static": "SG2", "hold_s": [0.5, 2.0]}]}),
     r"can last 14001 s, above the limit of 7200 s \(max_duration_s\)"),
    (lambda s: s.update(max_duration_s=0), r"max_duration_s: must be > 0"),
])
def test_scenario_validation_errors(change, message):
    scenario = base_scenario()
    change(scenario)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(scenario)


def test_composed_stream_longer_than_max_duration_stops_with_a_clear_error(data):
    # the holds and transitions allow 0.9 + 0.1 s; the dynamic gestures make the stream longer than 3 s
    scenario = base_scenario(max_duration_s=3.0, transition={"duration_s": 0.1},
                             sequence=[{"static": "SG1", "hold_s": 0.9}, {"repeat": 5, "items": [{"dynamic": "DG1"}]}])
    assert load_scenario(scenario).max_duration_s == 3.0
    with pytest.raises(ScenarioError, match=r"sequence\[1\]\.items\[0\]: the stream reaches \d+ s here, above the "
                                            r"limit of 3 s \(max_duration_s\)"):
        compose_dict(scenario, data)
    assert compose_dict(base_scenario(max_duration_s=3.0), data).duration_s < 3.0


def test_scenario_errors_that_need_the_data(data):
    if data[0].synthetic:  # scenario subjects are mapped onto the synthetic ones: only their number can be wrong
        n = len(np.unique(data[0].subjects))
        with pytest.raises(ScenarioError, match=rf"subjects: {n + 1} subjects, the synthetic static set has {n}"):
            compose_dict(base_scenario(subjects=list(range(1, n + 2))), data)
    else:
        with pytest.raises(ScenarioError, match=r"subjects: subject 99 not in the static data"):
            compose_dict(base_scenario(subjects=[99]), data)
    absent = int(max(data[1].subjects)) + 1
    with pytest.raises(ScenarioError, match=rf"dg_subjects: subject {absent} not in the dynamic data"):
        compose_dict(base_scenario(dg_subjects=[absent]), data)
    with pytest.raises(ScenarioError, match=r"dg_subjects: needs one entry per subject"):
        load_scenario(base_scenario(dg_subjects=[1, 2]))


def test_recording_for_the_driver_nodes(short, tmp_path):
    from gesture_hri.stream.recording_io import recording_from_bag, recording_from_stream

    recording = recording_from_stream(short)
    assert recording.glove is short.glove and len(recording.truth) == len(short.glove_stamps)
    k = int(np.flatnonzero(short.truth.phase == DYNAMIC)[3])
    assert recording.truth[k] == {"phase": DYNAMIC, "label": short.truth.label[k],
                                  "gesture_index": int(short.truth.gesture_index[k]),
                                  "completion": float(short.truth.completion[k]), "subject": short.truth.subject[k]}
    write_stream_bag(short, tmp_path / "bag")
    from_bag = recording_from_bag(tmp_path / "bag")
    np.testing.assert_array_equal(from_bag.tracker_stamps_ns, short.tracker_stamps)
    assert from_bag.truth == recording.truth


def test_rest_after_dynamic_holds_the_end_pose_before_the_next_transition(data):
    sequence = [{"dynamic": "DG3"}, {"dynamic": "DG5"}, {"static": "SG2", "hold_s": 1.0}]
    plain = compose_dict(base_scenario(sequence=sequence), data)
    rested = compose_dict(base_scenario(sequence=sequence, transition={"rest_after_dynamic_s": [0.4, 0.4]}), data)
    assert rested.duration_s == pytest.approx(plain.duration_s + 0.8, abs=0.02)
    for e in (e for e in rested.events if e.kind == "dynamic"):
        after = (rested.glove_stamps > e.end_stamp + 20 * MS) & (rested.glove_stamps < e.end_stamp + 380 * MS)
        assert np.all(rested.truth.phase[after] == IDLE)
        end = int(np.searchsorted(rested.hand_stamps, e.end_stamp))
        rest = rested.hand[end + 1:end + 40]
        assert np.abs(rest[:, channels.POSITION] - rested.hand[end, channels.POSITION]).max() < 0.5
