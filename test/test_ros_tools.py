"""Integration: `gesture-hri bag record|play|info` and `topic list|echo|hz` against a live graph."""
import json
import signal
import subprocess
import sys

import numpy as np
import pytest
from gesture_hri_msgs.msg import GloveFrame

from gesture_hri.ros import qos
from gesture_hri.ros.graph import ros_env
from gesture_hri.ros.time import to_ns
from gesture_hri.stream.bag import BagError, bag_info, read_messages
from gesture_hri.stream.compose import compose
from gesture_hri.stream.stream_bag import write_stream_bag

pytestmark = pytest.mark.ros

SCENARIO = {
    "name": "tools_test",
    "subjects": [3],
    "seed": 2,
    "sequence": [{"static": "SG3", "hold_s": 1.0}, {"dynamic": "DG2"}, {"idle": 0.5}],
}


def cli(domain_id, *args, timeout=60):
    return subprocess.run([sys.executable, "-m", "gesture_hri.cli.main", *args], env=ros_env(domain_id),
                          capture_output=True, text=True, timeout=timeout)


def cli_background(domain_id, *args):
    return subprocess.Popen([sys.executable, "-m", "gesture_hri.cli.main", *args], env=ros_env(domain_id),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def source_bag(tmp_path_factory):
    """The scenario composed on UC2017, or on the SYNTHETIC static set without it."""
    path = tmp_path_factory.mktemp("bags") / "source"
    write_stream_bag(compose(SCENARIO), path)
    return path


def flushed_counts(bag) -> dict:
    """Messages per topic that a recording in progress has flushed so far (empty while it has none)."""
    try:
        return {topic: entry["count"] for topic, entry in bag_info(bag)["topics"].items()}
    except (BagError, OSError):
        return {}


def test_record_captures_every_message_of_the_live_streams(nodes, probe, domain_id, source_bag, tmp_path):
    out = tmp_path / "recorded"
    recorder = cli_background(domain_id, "bag", "record", "/glove/raw", "/tracker/pose", "/ground_truth",
                              "-o", str(out), "--duration", "30")
    # Each driver starts 5 s after it has loaded the bag (alignment does not matter here).
    params = {"bag": str(source_bag), "start_delay": 5.0, "exit_when_done": True}
    glove = nodes.start("glove_driver", "glove_driver", params=params)
    tracker = nodes.start("tracker_driver", "tracker_driver", params=params)
    glove.wait(timeout=60)
    tracker.wait(timeout=60)
    source = bag_info(source_bag)
    expected = {topic: source["topics"][topic]["count"] for topic in ("/glove/raw", "/tracker/pose", "/ground_truth")}
    # The recorder flushes every second: wait until the bag on disk holds every message (or the deadline).
    probe.wait_for(lambda: flushed_counts(out) == expected, timeout=20, interval=0.2)
    recorder.send_signal(2)
    _, err = recorder.communicate(timeout=20)
    recorded = bag_info(out)
    assert recorded["storage"] == "mcap", err
    for topic in ("/glove/raw", "/tracker/pose", "/ground_truth"):
        assert recorded["topics"][topic]["count"] == source["topics"][topic]["count"], err
    # Same payloads: the glove values of the recorded bag equal the source's.
    src = [m.message.sensors for m in read_messages(source_bag, ["/glove/raw"])]
    rec = [m.message.sensors for m in read_messages(out, ["/glove/raw"])]
    np.testing.assert_array_equal(np.array(src), np.array(rec))


def test_play_publishes_the_bag_with_its_timing(probe, domain_id, source_bag):
    received = probe.collect(GloveFrame, "/glove/raw", qos.RELIABLE)  # play publishes reliably: every message
    source = bag_info(source_bag)
    n = source["topics"]["/glove/raw"]["count"]
    result = cli(domain_id, "bag", "play", str(source_bag), "--rate", "2", "--topics", "/glove/raw",
                 "--wait-for-subscribers", "15")
    assert result.returncode == 0, result.stderr
    assert probe.wait_for(lambda: len(received) >= n, timeout=20)
    assert len(received) == n
    # Headers are untouched (as with `ros2 bag play`), and the timing follows the bag at rate 2.
    stamps = [to_ns(m.header.stamp) for _, m in received]
    original = [to_ns(m.message.header.stamp) for m in read_messages(source_bag, ["/glove/raw"])]
    assert stamps == original
    # Paced at rate 2 (the schedule itself is ReplayClock's, unit-tested): not sent at once (the span is
    # most of the scheduled half of the bag's; the probe may pick the first message up late) and faster
    # than real time. Wide margins on purpose: this checks --rate, not the machine's speed.
    span_ns = received[-1][0] - received[0][0]
    assert 0.8 * (original[-1] - original[0]) / 2 < span_ns < original[-1] - original[0], span_ns * 1e-9


def test_topic_tools_on_a_live_graph(nodes, probe, domain_id, source_bag):
    seen = probe.collect(GloveFrame, "/glove/raw", qos.SENSOR)
    nodes.start("glove_driver", "glove_driver", params={"bag": str(source_bag), "loop": True})
    assert probe.wait_for(lambda: len(seen) > 10, timeout=60), "the driver never published"  # the graph is up
    listing = cli(domain_id, "topic", "list", "-t", "--wait", "3")
    assert "/glove/raw [gesture_hri_msgs/msg/GloveFrame]" in listing.stdout, listing.stderr
    echo = cli(domain_id, "topic", "echo", "/glove/raw", "-n", "2", "--json", "--timeout", "20")
    assert echo.returncode == 0, echo.stderr
    messages = [json.loads(line) for line in echo.stdout.splitlines()]
    assert len(messages) == 2 and len(messages[0]["sensors"]) == 22
    hz = cli(domain_id, "topic", "hz", "/glove/raw", "--duration", "3", "--timeout", "20")
    rates = [float(line.split()[-1]) for line in hz.stdout.splitlines() if line.startswith("average rate")]
    # The tool's own measure of the driver's 100 Hz (not a performance check: wide enough for a loaded machine).
    assert rates and rates[-1] == pytest.approx(100.0, rel=0.25), hz.stdout
    nodes.assert_alive()


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT])
def test_a_tool_stopped_while_it_waits_exits_130_without_a_traceback(probe, domain_id, stop):
    """TERM or Ctrl-C while `topic echo` waits for a topic (rclpy's handlers shut its context down): the command
    stops there, quietly, as after Ctrl-C anywhere else (exit status 130), and nothing after the wait runs."""
    echo = cli_background(domain_id, "topic", "echo", "/never_published", "--timeout", "60")
    try:
        assert probe.wait_for(lambda: "gesture_hri_topic_echo" in probe.node.get_node_names(), timeout=30)
        echo.send_signal(stop)
        out, err = echo.communicate(timeout=30)
    finally:
        if echo.poll() is None:
            echo.kill()
    assert echo.returncode == 130 and "Traceback" not in err and not out, err


INTERRUPTED_TOOL = """
from gesture_hri.ros.tool_node import tool_node
try:
    with tool_node("gesture_hri_test_tool") as node:
        node.context.try_shutdown()  # what rclpy's TERM / Ctrl-C handler does
        node.get_topic_names_and_types()
except KeyboardInterrupt:
    print("interrupted")
try:  # while the context is up, an error stays an error
    with tool_node("gesture_hri_test_tool"):
        raise ValueError("a real error")
except ValueError as exc:
    print(exc)
"""


def test_a_tool_interrupted_between_two_rclpy_calls_stops_as_after_ctrl_c(domain_id):
    """The signal can land between two calls: rclpy's handler has shut the context down, and the tool's next call
    on its node fails ("context is invalid", a CI run of 2026-12-25): that is the interruption, not an error.
    (A process of its own: rclpy.init installs its signal handlers in the process that calls it.)"""
    result = subprocess.run([sys.executable, "-c", INTERRUPTED_TOOL], env=ros_env(domain_id), capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.split() == ["interrupted", "a", "real", "error"], \
        result.stdout + result.stderr[-2000:]


def test_bag_info_and_errors(source_bag, tmp_path):
    info = cli(0, "bag", "info", str(source_bag), "--json")
    assert json.loads(info.stdout)["topics"]["/glove/raw"]["type"] == "gesture_hri_msgs/msg/GloveFrame"
    missing = cli(0, "bag", "info", str(tmp_path / "nope"))
    assert missing.returncode == 1 and "nope" in missing.stderr
