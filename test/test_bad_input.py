"""Bad configuration and bad input: model checks at load, one-line errors of nodes and CLI, dropped messages.

Runs on SYNTHETIC data (no UC2017 files needed): tiny models of the deployed kinds.
"""
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from gesture_hri_msgs.msg import GestureScores, HandFrame, MotionState, SegmentEvent
from rclpy.serialization import serialize_message

from gesture_hri.cli.main import main
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.synthetic_static import generate_static
from gesture_hri.errors import DEBUG_ENV
from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.persistence import ModelFormatError
from gesture_hri.recognition.static_models import StaticGestureClassifier
from gesture_hri.recognition.training import write_index
from gesture_hri.ros import qos
from gesture_hri.ros.graph import REPO
from gesture_hri.ros.time import from_ns, to_ns

MS = 1_000_000


@pytest.fixture(scope="module")
def static_set():
    return generate_static(n_subjects=2, reps_per_class=4, seed=0)


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory, static_set):
    """Tiny models of the deployed kinds, on SYNTHETIC data."""
    out = tmp_path_factory.mktemp("models")
    StaticGestureClassifier(method="knn").fit(static_set.frames, static_set.labels).save(
        out / "sg", class_names=static_set.class_names, role="sg")
    dynamic = generate_dynamic(n_subjects=2, reps_per_class=3, seed=0, static_set=static_set)
    RocketOnlineClassifier(kernels_per_dilation=4, n_biases=2, prefix_stride=10).fit(
        dynamic.samples, dynamic.labels).save(out / "dg_online", class_names=dynamic.class_names, role="dg_online")
    FullGestureClassifier(features="ci", method="lda").fit(dynamic.samples, dynamic.labels).save(
        out / "dg_full", class_names=dynamic.class_names, role="dg_full")
    write_index(out)
    return out


def _copy_with(models_dir, tmp_path, role, **fields):
    """A copy of ``models_dir`` whose ``role``/model.json has ``fields`` replaced."""
    import shutil

    copy = tmp_path / "models"
    shutil.copytree(models_dir, copy)
    path = copy / role / "model.json"
    meta = json.loads(path.read_text())
    meta.update(fields)
    path.write_text(json.dumps(meta))
    return copy


# -- models checked at load --------------------------------------------------------------------------------

def test_class_names_that_do_not_match_the_estimator_are_refused(models_dir, tmp_path):
    names = json.loads((models_dir / "sg" / "model.json").read_text())["class_names"]
    bad = _copy_with(models_dir, tmp_path, "sg", class_names=names[:-1])
    with pytest.raises(ModelFormatError, match=r"sg/model.json: 23 class names for an estimator with 24 classes"):
        load_deployed(bad)


def test_class_names_that_are_no_gesture_labels_are_refused(models_dir, tmp_path):
    """A model whose classes the decision stage does not know would give no command at all: refused at load."""
    names = json.loads((models_dir / "sg" / "model.json").read_text())["class_names"]
    bad = _copy_with(models_dir, tmp_path, "sg", class_names=[f"X{k}" for k in range(len(names))])
    with pytest.raises(ModelFormatError, match=r"models/sg: class names \['X0', 'X1', .*not static gesture"):
        load_deployed(bad)


def test_metadata_classes_that_differ_from_the_estimator_are_refused(models_dir, tmp_path):
    bad = _copy_with(models_dir, tmp_path, "dg_full", classes=list(range(1, 10)))
    with pytest.raises(ModelFormatError, match=r"dg_full/model.json: metadata classes .* differ from the estimator"):
        load_deployed(bad)


def test_online_and_full_dg_models_with_different_classes_are_refused(models_dir, tmp_path):
    names = json.loads((models_dir / "dg_full" / "model.json").read_text())["class_names"]
    bad = _copy_with(models_dir, tmp_path, "dg_full", class_names=names[::-1])
    with pytest.raises(ModelFormatError, match="online and full DG models have different classes"):
        load_deployed(bad)


def test_corrupt_or_missing_model_file_names_the_file(models_dir, tmp_path):
    import shutil

    copy = tmp_path / "models"
    shutil.copytree(models_dir, copy)
    (copy / "dg_online" / "model.joblib").write_bytes(b"not a pickle")
    with pytest.raises(ModelFormatError, match=r"dg_online/model.joblib: corrupt estimator file"):
        load_deployed(copy)
    (copy / "dg_online" / "model.joblib").unlink()
    with pytest.raises(ModelFormatError, match=r"dg_online/model.joblib: estimator file is missing"):
        load_deployed(copy)


# -- nodes: one line on bad configuration ------------------------------------------------------------------

def run_node(node, *ros_args, debug=False, domain_id=0):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop(DEBUG_ENV, None)
    if debug:
        env[DEBUG_ENV] = "1"
    cmd = [sys.executable, "-m", "gesture_hri.cli.main", "run", node, "--ros-args", *ros_args]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, cwd=REPO)


@pytest.mark.ros
def test_node_with_a_bad_models_directory_exits_with_one_line(models_dir, tmp_path, domain_id):
    names = json.loads((models_dir / "sg" / "model.json").read_text())["class_names"]
    bad = _copy_with(models_dir, tmp_path, "sg", class_names=names[:3])
    proc = run_node("sg_classifier", "-p", f"models_dir:={bad}", domain_id=domain_id)
    output = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 1
    assert output.splitlines() == [f"sg_classifier: error: {bad}/sg/model.json: 3 class names for an estimator "
                                   f"with 24 classes"]
    debug = run_node("sg_classifier", "-p", f"models_dir:={bad}", debug=True, domain_id=domain_id)
    assert debug.returncode == 1 and "Traceback" in debug.stderr and "load_deployed" in debug.stderr


@pytest.mark.ros
@pytest.mark.parametrize("node, ros_args, message", [
    ("dg_classifier", ("-p", "models_dir:=/nonexistent/models"), "/nonexistent/models/deployed.json: missing"),
    ("fusion", ("-p", "resync_frames:=0"), "resync_frames must be >= 1, got 0"),
    ("fusion", ("-p", "max_future:=soon"), "Trying to set parameter 'max_future' to 'soon'"),
])
def test_node_with_a_bad_parameter_exits_with_one_line(node, ros_args, message, domain_id):
    proc = run_node(node, *ros_args, domain_id=domain_id)
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1, lines
    assert lines[0].startswith(f"{node}: error: ") and message in lines[0]


@pytest.mark.ros
def test_in_a_group_a_parameter_one_node_has_is_that_node_s(domain_id):
    """A plain -p (or a /** section) reaches every node of a group: refused only if no node declares it."""
    import rclpy
    from rclpy.parameter import Parameter

    from gesture_hri.ros.params import check_overrides

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        def node(name, declares, given):
            made = rclpy.create_node(name, context=context, start_parameter_services=False,
                                     parameter_overrides=[Parameter(n, value=True if n == "use_sim_time" else 1.0)
                                                          for n in given])
            for n in declares:
                made.declare_parameter(n, 0.0)
            return made

        group = [node("a", ["stale_timeout"], ["stale_timeout", "use_sim_time"]), node("b", ["window"],
                                                                                      ["stale_timeout"])]
        check_overrides(group)  # stale_timeout is a's: b may be given it too
        group.append(node("c", ["window"], ["windw"]))
        with pytest.raises(ValueError, match=r"no parameter 'windw' \(did you mean 'window'\?\)") as caught:
            check_overrides(group)
        assert caught.value.node is group[2]
        for made in group:
            made.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
def test_node_given_a_parameter_it_does_not_have_refuses_to_run(tmp_path, domain_id):
    """rclpy ignores an override the node never declares: a misspelled name would run with the default."""
    params = tmp_path / "decision.yaml"
    params.write_text("decision:\n  ros__parameters:\n    tau_statc: 0.5\n")
    for ros_args in (("--params-file", str(params)), ("-p", "tau_statc:=0.5")):
        proc = run_node("decision", *ros_args, domain_id=domain_id)
        errors = [line for line in (proc.stdout + proc.stderr).splitlines() if "error" in line]
        assert proc.returncode == 1 and len(errors) == 1, proc.stdout + proc.stderr
        assert errors[0].startswith("decision: error: no parameter 'tau_statc' (did you mean 'tau_static'?)")


# -- CLI: every sub-command gives one line -----------------------------------------------------------------

def _one_error_line(capsys, command):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    (line,) = err.splitlines()
    assert line.startswith(f"gesture-hri {command}: error: ")
    return line


def test_calibrate_refuses_an_output_it_must_not_replace_before_the_search(tmp_path, capsys, monkeypatch):
    """A file that is no parameter file of the node, the scenario it reads, or a missing directory: one line,
    before any stream is composed; nothing written."""
    monkeypatch.delenv(DEBUG_ENV, raising=False)
    notes, scenario = tmp_path / "notes.yaml", tmp_path / "scenario.yaml"
    notes.write_text("my: notes\n")
    scenario.write_text("name: mine\n")
    shared = tmp_path / "shared.yaml"  # the segmentation's parameters and another node's: the other would be lost
    shared.write_text("segmentation:\n  ros__parameters: {window: 15}\nfusion:\n  ros__parameters: {}\n")
    for out, message in ((notes, "is not a parameter file of the segmentation node"),
                         (shared, "is not a parameter file of the segmentation node alone"),
                         (tmp_path, "is not a parameter file of the segmentation node"),
                         (scenario, "is an input of this run"),
                         (tmp_path / "no_dir" / "seg.yaml", "no directory")):
        assert main(["calibrate", "--scenario", str(scenario), "--out", str(out)]) == 1
        assert message in _one_error_line(capsys, "calibrate")
    assert notes.read_text() == "my: notes\n" and scenario.read_text() == "name: mine\n"
    assert "fusion" in shared.read_text()
    from gesture_hri.online.offline import load_variant  # what calibrate composes: errors name file and overrides
    from gesture_hri.stream.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=r"default.yaml \(with \{'seed': 3, 'hold_s': 'long'\}\): hold_s"):
        load_variant("default", seed=3, hold_s="long")
    with pytest.raises(SystemExit):
        main(["calibrate", "--maxiter", "0"])
    assert "must be >= 1" in capsys.readouterr().err


def test_train_on_a_corrupt_data_file_gives_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(DEBUG_ENV, raising=False)
    (tmp_path / "SG24_dataset_euler.h5").write_bytes(b"garbage")
    rc = main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "models"), "--no-progress"])
    assert rc == 1
    assert "SG24_dataset_euler.h5: not a readable HDF5 file" in _one_error_line(capsys, "train")
    assert not (tmp_path / "models").exists()


def test_score_stream_on_a_corrupt_bag_gives_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(DEBUG_ENV, raising=False)
    bag = tmp_path / "bag"
    bag.mkdir()
    for content, message in ((b"rosbag2_bagfile_information: [", "metadata.yaml: not valid YAML"),
                             (b"", "metadata.yaml: no rosbag2_bagfile_information mapping"),
                             (bytes(range(128, 256)), "metadata.yaml: not a text file"),
                             (b"rosbag2_bagfile_information: {version: 9}", "corrupt or truncated bag")):
        (bag / "metadata.yaml").write_bytes(content)
        assert main(["score-stream", "--bag", str(bag), "--offline"]) == 1
        assert message in _one_error_line(capsys, "score-stream"), content


def test_a_user_yaml_file_that_is_binary_empty_or_not_yaml_gives_one_line_naming_it(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(DEBUG_ENV, raising=False)
    scenario = tmp_path / "scenario.yaml"
    for content, message in ((bytes(range(128, 256)), "not a text file"), (b"items: [", "not valid YAML"),
                             (b"", "scenario: expected a mapping")):
        scenario.write_bytes(content)
        assert main(["compose", "--scenario", str(scenario)]) == 2
        assert f"{scenario}: {message}" in capsys.readouterr().err, content
    from gesture_hri.operator.task import TaskScriptError, load_task
    task = tmp_path / "task.yaml"
    task.write_bytes(bytes(range(128, 256)))
    with pytest.raises(TaskScriptError, match="task.yaml: not a text file"):
        load_task(task)
    task.write_text(f"goals: [{{name: a}}]\ngestures: {tmp_path / 'missing.yaml'}\n")
    with pytest.raises(TaskScriptError, match="missing.yaml: no such parameter file"):
        load_task(task)


def test_a_parameter_file_may_name_the_node_fully_qualified(tmp_path):
    from gesture_hri.online.params_file import check_parameters_out, read_node_parameters

    path = tmp_path / "seg.yaml"
    path.write_text("/segmentation:\n  ros__parameters: {window: 15}\n")
    assert read_node_parameters(path, "segmentation") == {"window": 15}
    check_parameters_out(path, "segmentation")  # a re-run may replace it
    with pytest.raises(ValueError, match="expected 'fusion: {ros__parameters"):
        read_node_parameters(path, "fusion")


def test_debug_flag_adds_the_traceback(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(DEBUG_ENV, raising=False)
    assert main(["--debug", "score-stream", "--bag", str(tmp_path / "missing"), "--offline"]) == 1
    err = capsys.readouterr().err
    assert "gesture-hri score-stream: error: " in err and "Traceback" in err


def test_score_stream_from_another_directory_finds_the_shipped_parameters(models_dir, static_set, tmp_path):
    from gesture_hri.stream.compose import compose
    from gesture_hri.stream.stream_bag import write_stream_bag

    scenario = {"name": "cwd_test", "subjects": [1], "seed": 1,
                "sequence": [{"idle": 0.5}, {"static": "SG2", "hold_s": 1.0}, {"idle": 0.5}]}
    bag = tmp_path / "bag"
    write_stream_bag(compose(scenario, static_set=static_set), bag)
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k != DEBUG_ENV}
    proc = subprocess.run([sys.executable, "-m", "gesture_hri.cli.main", "score-stream", "--bag", str(bag),
                           "--models", str(models_dir), "--offline", "--json"],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr

    def refuse(constant):
        raise AssertionError(f"score-stream --json printed {constant}, which is no JSON")

    result = json.loads(proc.stdout, parse_constant=refuse)  # strict: no NaN (no early commits here: null)
    assert result["mode"] == "offline" and result["frames_in"] == 200 and result["earliness_median"] is None


def test_score_stream_refuses_a_bag_without_ground_truth(tmp_path, capsys, monkeypatch):
    from gesture_hri.stream import stream_bag

    monkeypatch.delenv(DEBUG_ENV, raising=False)
    recording = {"topics": {"/glove/raw": {}, "/tracker/pose": {}}}  # what `bag record` of the sensors holds
    monkeypatch.setattr(stream_bag, "bag_info", lambda path: recording)
    assert main(["score-stream", "--bag", str(tmp_path / "recording"), "--offline"]) == 1
    assert "no /ground_truth in the bag" in _one_error_line(capsys, "score-stream")


# -- recognition nodes: bad messages dropped, counted, logged; the stream goes on --------------------------

def hand_frame(stamp_ns, seq, glove=100.0, tracker=(50.0, 0.0, 0.0, 0.0, 0.0, 0.0)):
    msg = HandFrame()
    msg.header.stamp = from_ns(stamp_ns)
    msg.header.frame_id = "hand"
    msg.channels = list(tracker) + [glove] * 22
    msg.seq = seq
    return msg


def truncated(msg) -> bytes:
    data = serialize_message(msg)
    return data[: len(data) // 2]


def until_answered(probe, publish, answers, timeout=30.0) -> int:
    """Publish good messages one at a time until the node answers one: discovery is complete both ways, and
    best-effort messages sent from now on reach it. Returns how many were published."""
    deadline, sent = time.monotonic() + timeout, 0
    while time.monotonic() < deadline:
        publish(sent)
        sent += 1
        if probe.wait_for(lambda: len(answers) > 0, timeout=0.5):
            return sent
    raise AssertionError("the node never answered")


@pytest.mark.ros
def test_segmentation_drops_bad_frames_and_resynchronises(nodes, probe):
    states = probe.collect(MotionState, "/motion/state", qos.SENSOR)
    nodes.start("segmentation", "segmentation")
    pub = probe.node.create_publisher(HandFrame, "/hand/frame", qos.SENSOR)
    t0 = time.time_ns()
    warm = until_answered(probe, lambda k: pub.publish(hand_frame(t0 + k * 10 * MS, k)), states)
    base, t1, seq = len(states), t0 + warm * 10 * MS, warm
    for i in range(20):
        pub.publish(hand_frame(t1 + i * 10 * MS, seq := seq + 1))
    pub.publish(hand_frame(t1 + 190 * MS, seq := seq + 1))                    # the last one's stamp again
    pub.publish(hand_frame(t1 + 200 * MS, seq := seq + 1, glove=float("nan")))  # NaN glove: not a fused frame
    pub.publish(hand_frame(t1 + 210 * MS, seq := seq + 1, glove=300.0))         # beyond the glove's range
    pub.publish(truncated(hand_frame(t1 + 220 * MS, seq + 1)))                  # does not deserialize
    pub.publish(hand_frame(t1 + 3600 * 10**9, seq := seq + 1))                 # an hour ahead of the clock
    pub.publish(hand_frame(t1 + 230 * MS, seq := seq + 1))                     # good
    back = t1 - 60 * 10**9  # the stream's clock jumps back a minute: 3 frames dropped, then resynchronised
    for i in range(30):
        pub.publish(hand_frame(back + i * 10 * MS, seq := seq + 1))
    expected = base + 20 + 1 + 27  # every good frame, the ones after the jump too once resynchronised
    assert probe.wait_for(lambda: len(states) >= expected, timeout=10)
    nodes.assert_alive()
    nodes.stop("segmentation")
    assert len(states) == expected
    log = nodes.log("segmentation")
    assert "'out_of_order': 4" in log and "'resync': 1" in log
    for cause in ("glove_nan", "glove_out_of_range", "frame_malformed", "future"):
        assert f"'{cause}': 1" in log and f"[{cause}]" in log


def static_sample(stamp_ns, segment_id, values):
    msg = SegmentEvent()
    msg.header.stamp = from_ns(stamp_ns)
    msg.event = SegmentEvent.STATIC_SAMPLE
    msg.segment_id = segment_id
    msg.frame = [float(v) for v in values]
    return msg


@pytest.mark.ros
def test_classifiers_drop_bad_messages_and_keep_classifying(nodes, probe, models_dir, static_set):
    static_scores = probe.collect(GestureScores, "/gesture/static_scores", qos.RELIABLE)
    dynamic_scores = probe.collect(GestureScores, "/gesture/dynamic_scores", qos.RELIABLE)
    nodes.start("sg_classifier", "sg_classifier", params={"models_dir": str(models_dir)})
    nodes.start("dg_classifier", "dg_classifier", params={"models_dir": str(models_dir), "min_excursion_cm": 0.0})
    events = probe.node.create_publisher(SegmentEvent, "/segment/events", qos.RELIABLE)
    frames = probe.node.create_publisher(HandFrame, "/hand/frame", qos.SENSOR)
    assert probe.wait_for(lambda: events.get_subscription_count() >= 2 and frames.get_subscription_count()
                          and probe.node.count_publishers("/gesture/static_scores")
                          and probe.node.count_publishers("/gesture/dynamic_scores"), timeout=60)
    t0 = time.time_ns()
    good = static_set.frames[0]
    events.publish(static_sample(t0, 1, good[:5]))                             # 5 of 28 values
    events.publish(static_sample(t0 + MS, 2, np.r_[np.nan, good[1:]]))         # NaN (tracker channel)
    events.publish(truncated(static_sample(t0 + 2 * MS, 3, good)))             # does not deserialize
    events.publish(static_sample(t0 + 3 * MS, 4, good))                        # good: classified
    events.publish(static_sample(t0 + 2 * MS, 5, good))                        # stamped before the last one
    events.publish(SegmentEvent(event=9, segment_id=6))                        # unknown kind (DG node)
    start = SegmentEvent(event=SegmentEvent.DYNAMIC_START, segment_id=7, start_stamp=from_ns(t0))
    start.header.stamp = from_ns(t0)
    events.publish(start)

    def frame(k):
        return hand_frame(t0 + k * 10 * MS, k, tracker=(50.0 + k, 0.0, 0.0, 0.0, 0.0, 0.0))

    warm = until_answered(probe, lambda k: frames.publish(frame(k)), dynamic_scores)
    # A hand frame stamped a year ahead used to lock the DG ring buffer out for good.
    frames.publish(hand_frame(t0 + 365 * 24 * 3600 * 10**9, 0))
    for k in range(warm, warm + 12):
        frames.publish(frame(k))
    last = t0 + (warm + 11) * 10 * MS
    assert probe.wait_for(lambda: len(static_scores) >= 1 and any(to_ns(m.header.stamp) == last
                                                                   for _, m in dynamic_scores), timeout=20)
    nodes.assert_alive()
    nodes.stop("sg_classifier")
    nodes.stop("dg_classifier")
    assert [m.segment_id for _, m in static_scores] == [4]
    assert {m.segment_id for _, m in dynamic_scores} == {7}
    sg_log, dg_log = nodes.log("sg_classifier"), nodes.log("dg_classifier")
    for cause in ("wrong_size", "tracker_nan", "event_malformed", "out_of_order"):
        assert f"'{cause}': 1" in sg_log and f"[{cause}]" in sg_log
    assert "'unknown_event': 1" in dg_log and "'future': 1" in dg_log and "[future]" in dg_log


@pytest.mark.ros
def test_fusion_keeps_fusing_after_future_stamps_and_counts_a_short_glove_frame(nodes, probe):
    from geometry_msgs.msg import PoseStamped
    from gesture_hri_msgs.msg import GloveFrame

    fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
    nodes.start("fusion", "fusion", params={"max_wait": 0.01})
    glove_pub = probe.node.create_publisher(GloveFrame, "/glove/raw", qos.SENSOR)
    pose_pub = probe.node.create_publisher(PoseStamped, "/tracker/pose", qos.SENSOR)

    def glove(stamp_ns):
        msg = GloveFrame()
        msg.header.stamp = from_ns(stamp_ns)
        msg.sensors = [100.0] * 22
        return msg

    def pose(stamp_ns):
        msg = PoseStamped()
        msg.header.stamp = from_ns(stamp_ns)
        msg.pose.position.x, msg.pose.orientation.w = 0.5, 1.0
        return msg

    sent = []

    def pair(_k=None):  # a live sensor: stamped with the clock when sent
        stamp = max(time.time_ns(), sent[-1] + 2 * MS if sent else 0)
        pose_pub.publish(pose(stamp - MS))
        glove_pub.publish(glove(stamp))
        sent.append(stamp)

    until_answered(probe, pair, fused)
    base, first = len(fused), len(sent)
    now = time.time_ns()
    glove_pub.publish(glove(now + 365 * 24 * 3600 * 10**9))  # a year ahead
    glove_pub.publish(glove(now + 3 * 10**9))                # 3 s ahead
    pose_pub.publish(pose(now + 365 * 24 * 3600 * 10**9))
    short = serialize_message(glove(now))
    glove_pub.publish(short[: len(short) - 17 * 8])          # a glove frame with 5 of 22 values
    for _ in range(20):
        pair()
    assert probe.wait_for(lambda: len(fused) >= base + 20, timeout=10)
    nodes.assert_alive()
    nodes.stop("fusion")
    after = [m for _, m in fused[base:]]
    assert len(after) == 20 and not any(m.tracker_stale for m in after)
    assert [to_ns(m.header.stamp) for m in after] == sent[first:]
    log = nodes.log("fusion")
    assert "'glove_future': 2" in log and "'tracker_future': 1" in log and "'glove_malformed': 1" in log
    assert "[glove_future]" in log and "[tracker_future]" in log and "[glove_malformed]" in log
