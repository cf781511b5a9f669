"""`gesture-hri enroll --bag --prompts`: the enrolment scenario, blocks of a recorded session matched to prompts."""
import json
import os
from collections import Counter

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # noqa: E402 (before torch loads: see enroll_cmd)

import pytest  # noqa: E402
from enroll_fixtures import USER_DYNAMIC, USER_STATIC, make_base, make_data_dir  # noqa: E402

from gesture_hri.cli.main import main  # noqa: E402
from gesture_hri.data.synthetic import generate_dynamic  # noqa: E402
from gesture_hri.data.synthetic_static import generate_static  # noqa: E402
from gesture_hri.online.enrollment_session import prompt_schedule  # noqa: E402
from gesture_hri.online.offline import scenario_variant  # noqa: E402
from gesture_hri.recognition.deployed import load_deployed  # noqa: E402
from gesture_hri.recognition.enrollment import ENROLLMENT_FILE, REPORT_FILE  # noqa: E402
from gesture_hri.stream.compose import compose  # noqa: E402
from gesture_hri.stream.scenario import load_scenario  # noqa: E402
from gesture_hri.stream.stream_bag import write_stream_bag  # noqa: E402

MAX_SESSION_S = 180.0  # the user's time for "every class twice" (issue 9)


def user_data():
    static = generate_static(n_subjects=4, reps_per_class=6, seed=0)
    return static, generate_dynamic(n_subjects=3, reps_per_class=4, seed=0, static_set=static)


def compose_bag(scenario, path):
    static, dynamic = user_data()
    stream = compose(scenario, static_set=static, dynamic_set=dynamic)
    write_stream_bag(stream, path)
    return stream


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """Base models, and a bag of the enrolment scenario performed by an unseen (synthetic) user."""
    root = tmp_path_factory.mktemp("session")
    base = make_base(root / "base", make_data_dir(root / "data"))
    scenario = scenario_variant("enrollment", subjects=[USER_STATIC], dg_subjects=[USER_DYNAMIC])
    stream = compose_bag(scenario, root / "bag")
    return base, root / "bag", stream


def test_enrollment_scenario_prompts_every_class_twice_within_three_minutes():
    scenario = load_scenario("enrollment")
    prompts, total_s = prompt_schedule(scenario)
    assert total_s <= MAX_SESSION_S
    counts = Counter(p.label for p in prompts)
    assert counts == {**{f"SG{k}": 2 for k in range(1, 25)}, **{f"DG{k}": 2 for k in range(1, 11)}}
    assert all(b.start_s >= a.end_s for a, b in zip(prompts, prompts[1:]))


def test_recorded_session_blocks_match_their_prompts_and_the_rest_is_reported(session, tmp_path, capsys):
    base, bag, stream = session
    assert stream.duration_s <= MAX_SESSION_S  # as composed (real gesture durations), not only as scheduled
    out = tmp_path / "enrolled"
    code = main(["enroll", "--models", str(base), "--bag", str(bag), "--prompts", "enrollment", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "prompts matched" in captured.err
    report = json.loads((out / REPORT_FILE).read_text())
    # the stream's gestures are the prompts in order; every match lies on its own gesture
    assert report["prompts"] == len(stream.events) == 68
    assert report["matched"] >= 66
    for m in report["matches"]:
        event = stream.events[m["prompt"]]
        assert event.label == m["label"]
        start = m["block_start_s"] + stream.start_ns / 1e9
        assert event.start_stamp / 1e9 - 1.0 <= start <= event.end_stamp / 1e9
    # transitions between gestures and the rest after dynamic ones match no prompt: listed; the dynamic ones that
    # moved as far as a training block must (training_excursion_cm) are the user's non-gesture samples
    assert report["unmatched_blocks"] and {b["kind"] for b in report["unmatched_blocks"]} == {"static", "dynamic"}
    assert len(report["missed_prompts"]) == 68 - report["matched"]
    record = json.loads((out / ENROLLMENT_FILE).read_text())
    assert record["adapted"] == ["sg", "dg_online", "dg_full"]
    ng = report["non_gesture_samples"]
    assert ng == record["user_samples"]["dynamic"].get("NG", 0)
    assert sum(record["user_samples"]["static"].values()) + sum(record["user_samples"]["dynamic"].values()) \
        == report["matched"] + ng
    load_deployed(out)


def test_a_session_s_unmatched_blocks_that_move_are_its_non_gesture_samples(session):
    from gesture_hri.data.uc2017 import NON_GESTURE
    from gesture_hri.online.dynamic_block import excursion_cm
    from gesture_hri.online.enrollment_session import session_samples
    from gesture_hri.online.offline import fuse_stream
    from gesture_hri.online.segmentation import SegmentationParams
    from gesture_hri.recognition.enrollment import UserSamples, without_non_gestures

    _, _, stream = session
    fused = fuse_stream(stream)
    scenario = load_scenario("enrollment")
    args = (fused.stamps_ns, fused.frames, scenario, SegmentationParams(), stream.start_ns)
    _, every, _ = session_samples(*args, non_gesture_excursion_cm=0.0)  # every unmatched dynamic block
    ng_label = every.class_names.index(NON_GESTURE) + 1
    moves = sorted(excursion_cm(s) for s, label in zip(every.samples, every.labels) if label == ng_label)
    assert len(moves) >= 2, moves  # (this small user's transitions move less than the 8 cm of a training block)
    threshold = moves[len(moves) // 2]
    _, dynamic, report = session_samples(*args, non_gesture_excursion_cm=threshold)
    ng = [s for s, label in zip(dynamic.samples, dynamic.labels) if label == ng_label]
    assert len(ng) == report["non_gesture_samples"] == sum(m >= threshold for m in moves) >= 1
    assert all(excursion_cm(s) >= threshold for s in ng)
    _, none, report_none = session_samples(*args, non_gesture_excursion_cm=None)
    assert report_none["non_gesture_samples"] == 0 and NON_GESTURE not in {none.class_names[c - 1]
                                                                            for c in none.labels}
    assert len(none) == len(dynamic) - len(ng)
    wider = session_samples(*args, non_gesture_excursion_cm=1000.0)[2]
    assert wider["non_gesture_samples"] == 0
    # base DG models without a non-gesture class: the samples are left out, the gestures kept
    user = UserSamples(None, dynamic, "session")
    kept = without_non_gestures(user, {"dynamic": tuple(f"DG{k}" for k in range(1, 11))}, log=lambda *_: None)
    assert len(kept.dynamic) == len(none) and NON_GESTURE not in kept.dynamic.class_names
    assert without_non_gestures(user, {"dynamic": dynamic.class_names}, log=lambda *_: None) is user


def test_enrolment_with_a_session_s_non_gesture_samples_adapts_and_records_them(session, tmp_path):
    from gesture_hri.online.enrollment_session import session_samples
    from gesture_hri.online.offline import fuse_stream
    from gesture_hri.online.segmentation import SegmentationParams
    from gesture_hri.recognition.enrollment import EnrollmentParams, UserSamples, enroll

    base, _, stream = session
    fused = fuse_stream(stream)
    static, dynamic, report = session_samples(fused.stamps_ns, fused.frames, load_scenario("enrollment"),
                                              SegmentationParams(), stream.start_ns, non_gesture_excursion_cm=0.0)
    assert report["non_gesture_samples"] >= 1
    record = enroll(base, UserSamples(static, dynamic, "session"), tmp_path / "enrolled",
                    EnrollmentParams(min_per_class=0), report=report, log=lambda *_: None)
    assert record["user_samples"]["dynamic"]["NG"] == report["non_gesture_samples"]
    assert 0.5 <= record["base_agreement"]["dynamic"] <= 1.0  # on the prompted gestures only
    saved = json.loads((tmp_path / "enrolled" / REPORT_FILE).read_text())
    assert saved["non_gesture_samples"] == report["non_gesture_samples"]
    assert sum(e["non_gesture"] for e in saved["unmatched_blocks"]) == report["non_gesture_samples"]
    load_deployed(tmp_path / "enrolled")


def test_prompt_schedule_that_does_not_fit_the_bag_is_an_error_with_the_report(session, tmp_path, capsys):
    base, _, _ = session
    other = {"name": "other", "subjects": [USER_STATIC], "dg_subjects": [USER_DYNAMIC], "sequence": [
        {"idle": 1.0}, {"static": "SG1", "hold_s": 1.5}, {"dynamic": "DG3"}, {"static": "SG5", "hold_s": 1.5},
        {"idle": 1.0}]}
    compose_bag(other, tmp_path / "short")
    out = tmp_path / "enrolled"
    code = main(["enroll", "--models", str(base), "--bag", str(tmp_path / "short"), "--prompts", "enrollment",
                 "--out", str(out)])
    assert code == 2
    assert "do not belong together" in capsys.readouterr().err
    assert not out.exists()
    report = json.loads((tmp_path / "enrolled-enrollment_report.json").read_text())
    assert report["schedule_s"] > 100 and report["recording_s"] < 10
    mine = tmp_path / "mine-enrollment_report.json"  # a file of the report's name that is not one: left alone
    mine.write_text("my notes")
    assert main(["enroll", "--models", str(base), "--bag", str(tmp_path / "short"), "--prompts", "enrollment",
                 "--out", str(tmp_path / "mine")]) == 2
    err = capsys.readouterr().err
    assert "do not belong together" in err and "is no enrolment report" in err and mine.read_text() == "my notes"
    assert main(["enroll", "--models", str(base), "--bag", str(tmp_path / "short"), "--prompts", "enrollment",
                 "--out", str(tmp_path / "no_such_dir" / "enrolled")]) == 2  # refused before the bag is read
    err = capsys.readouterr().err
    assert "no_such_dir: no such directory" in err and "do not belong together" not in err


def test_session_where_half_the_prompts_were_not_performed_is_an_error(session, tmp_path, capsys):
    base, _, _ = session
    scenario = load_scenario("enrollment")
    prompts, total_s = prompt_schedule(scenario)
    half = prompts[len(prompts) // 2]
    items, gestures = [], 0
    for item in scenario.items:  # the first half as prompted, then the hand at rest until the end
        if item.kind == "idle":
            items.append({"idle": item.duration_s[0]})
            continue
        if gestures == half.index:
            break
        gestures += 1
        items.append({"static": item.label, "hold_s": item.duration_s[0]} if item.kind == "static"
                     else {"dynamic": item.label})
    items.append({"idle": total_s - half.start_s + 1.0})
    variant = scenario_variant("enrollment", subjects=[USER_STATIC], dg_subjects=[USER_DYNAMIC], sequence=items)
    compose_bag(variant, tmp_path / "half")
    code = main(["enroll", "--models", str(base), "--bag", str(tmp_path / "half"), "--prompts", "enrollment",
                 "--out", str(tmp_path / "enrolled")])
    assert code == 2
    assert "prompts matched a segmented block" in capsys.readouterr().err
    report = json.loads((tmp_path / "enrolled-enrollment_report.json").read_text())
    assert report["matched"] <= half.index and len(report["missed_prompts"]) >= len(prompts) - half.index


LIVE_SEQUENCE = [{"idle": 1.0}, {"dynamic": "DG3"}, {"static": "SG1"}, {"dynamic": "DG1"}, {"static": "SG5"},
                 {"dynamic": "DG7"}, {"static": "SG10"}, {"idle": 1.0}]


@pytest.mark.ros
def test_live_session_records_the_sensors_and_enrolls(session, tmp_path, domain_id, nodes, probe):
    """The guided session with drivers replaying a composed performance of its prompts standing in for the sensors."""
    import subprocess
    import sys
    import time

    import yaml

    from builtin_interfaces.msg import Time

    from gesture_hri.ros import qos
    from gesture_hri.ros.graph import REPO, ros_env
    from gesture_hri.ros.replay_driver import START_TOPIC
    from gesture_hri.ros.time import from_ns
    from gesture_hri.stream.bag import bag_info

    base, _, _ = session
    prompts = tmp_path / "prompts.yaml"
    prompts.write_text(yaml.safe_dump(scenario_variant("enrollment", subjects=[USER_STATIC],
                                                       dg_subjects=[USER_DYNAMIC], sequence=LIVE_SEQUENCE)))
    stream = compose_bag(load_scenario(prompts), tmp_path / "performed")
    out, recorded = tmp_path / "enrolled", tmp_path / "recorded"
    cmd = [sys.executable, "-m", "gesture_hri.cli.main", "enroll", "--live", "--prompts", str(prompts),
           "--models", str(base), "--out", str(out), "--record", str(recorded), "--allow-missing-classes",
           "--sensor-timeout", "120"]
    log_path = tmp_path / "enroll.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=ros_env(domain_id), cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        try:
            # the drivers load the bag and wait for the start time (as run_pipeline.sh runs them), which is
            # sent once enroll has subscribed to both sensor topics and both drivers to the start topic
            for driver in ("glove_driver", "tracker_driver"):
                nodes.start(driver, driver, params={"bag": str(tmp_path / "performed"), "wait_for_start": True})
            start_pub = probe.node.create_publisher(Time, "/" + START_TOPIC, qos.LATCHED)
            armed = probe.wait_for(lambda: proc.poll() is not None or (
                probe.node.count_subscribers("/glove/raw") >= 1 and probe.node.count_subscribers("/tracker/pose") >= 1
                and probe.node.count_publishers("/glove/raw") >= 1 and probe.node.count_publishers("/tracker/pose") >= 1
                and start_pub.get_subscription_count() == 2), timeout=180)
            assert armed and proc.poll() is None, "enroll or the drivers did not come up: " + log_path.read_text()
            start_pub.publish(from_ns(time.time_ns() + 1_000_000_000))
            code = proc.wait(timeout=stream.duration_s + 120)
        finally:
            if proc.poll() is None:
                proc.kill()
    output = (tmp_path / "enroll.log").read_text()
    assert code == 0, output
    assert "[ 6/6] SG10" in output  # the prompts were shown, with progress
    info = bag_info(recorded)
    assert info["topics"]["/glove/raw"]["count"] >= 0.95 * len(stream.glove_stamps)
    assert info["topics"]["/tracker/pose"]["count"] >= 0.95 * len(stream.tracker_stamps)
    assert "/ground_truth" not in info["topics"]
    report = json.loads((out / REPORT_FILE).read_text())
    assert report["prompts"] == 6 and report["matched"] == 6
    assert [m["label"] for m in report["matches"]] == [e.label for e in stream.events]
    record = json.loads((out / ENROLLMENT_FILE).read_text())
    dynamic = {k: v for k, v in record["user_samples"]["dynamic"].items() if k != "NG"}  # (+ transitions, if any)
    assert record["user_samples"]["static"] == {"SG1": 1, "SG5": 1, "SG10": 1}
    assert dynamic == {"DG1": 1, "DG3": 1, "DG7": 1}
    assert record["user_samples"]["dynamic"].get("NG", 0) == report["non_gesture_samples"]
    load_deployed(out)
