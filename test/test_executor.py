"""The executor of a node process: events (EventsExecutor, default) or single, by option or environment.

Checked with a real node under each executor: its subscriptions, timers (fusion's flush
timer releases a glove frame that has no tracker frame after it) and parameter services
work, and Ctrl-C closes it cleanly (its close() logs the counters at exit). The nodes' own integration tests run with the default.
"""
import ast
import re
import signal
import subprocess
import sys
import time

import pytest

from gesture_hri.ros.graph import REPO, Probe, fresh_domain_id, ros_env
from gesture_hri.ros.node_main import DEFAULT_EXECUTOR, EXECUTOR_ENV, executor_kind, failing_node


def test_executor_kind_from_option_environment_or_default(monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    assert executor_kind() == DEFAULT_EXECUTOR == "events"
    monkeypatch.setenv(EXECUTOR_ENV, "single")
    assert executor_kind() == "single"
    assert executor_kind("events") == "events"  # the option wins
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(ValueError, match="executor 'multi': expected one of events, single"):
        executor_kind()


def test_failing_node_is_the_innermost_node_in_the_traceback():
    class Part:
        def work(self):
            raise RuntimeError("deep")

    class Owner:
        def __init__(self, other=None):
            self.part, self.other = Part(), other

        def callback(self):
            if self.other is not None:
                return self.other.callback()
            return self.part.work()

    inner = Owner()
    outer = Owner(inner)
    try:
        outer.callback()
    except RuntimeError as exc:
        assert failing_node(exc, [outer, inner]) is inner
        assert failing_node(exc, [outer]) is outer
        assert failing_node(exc, []) is None


def test_run_rejects_an_unknown_executor_before_starting_anything(monkeypatch, capsys):
    from gesture_hri.cli.main import main as cli_main

    monkeypatch.setenv(EXECUTOR_ENV, "fast")
    assert cli_main(["run", "fusion"]) == 1
    assert "fusion: error: executor 'fast': expected one of events, single" in capsys.readouterr().err


@pytest.mark.ros
@pytest.mark.timeout(120)
@pytest.mark.parametrize("executor", ["events", "single"])
def test_fusion_fuses_answers_parameter_requests_and_stops_cleanly_under_each_executor(executor, tmp_path):
    from geometry_msgs.msg import PoseStamped
    from gesture_hri_msgs.msg import GloveFrame, HandFrame
    from rcl_interfaces.srv import GetParameters

    from gesture_hri.ros import qos
    from gesture_hri.ros.time import from_ns, to_ns

    domain = fresh_domain_id()
    log = open(tmp_path / "fusion.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "gesture_hri.cli.main", "run", "--executor", executor, "fusion",
                             "--ros-args", "-p", "max_wait:=0.02"], env=ros_env(domain), stdout=log,
                            stderr=subprocess.STDOUT, cwd=REPO)
    probe = Probe(domain)
    try:
        frames = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
        glove = probe.node.create_publisher(GloveFrame, "/glove/raw", qos.SENSOR)
        tracker = probe.node.create_publisher(PoseStamped, "/tracker/pose", qos.SENSOR)
        assert probe.wait_for(lambda: glove.get_subscription_count() and tracker.get_subscription_count()
                              and probe.node.count_publishers("/hand/frame"), timeout=60), \
            (tmp_path / "fusion.log").read_text()
        ms = 1_000_000
        t0 = time.time_ns()

        def send(glove_ns, pose_ns=None):
            if pose_ns is not None:
                pose = PoseStamped()
                pose.header.stamp = from_ns(pose_ns)
                pose.pose.orientation.w = 1.0
                tracker.publish(pose)
            msg = GloveFrame()
            msg.header.stamp = from_ns(glove_ns)
            msg.sensors = [100.0] * 22
            glove.publish(msg)

        # warm-up, stamped before the test frames: once its frame comes back, both directions are matched
        warmups = 0
        for k in range(100):
            send(t0 - 500 * ms + 2 * k * ms, t0 - 500 * ms + 2 * k * ms + ms)
            warmups += 1
            if probe.wait_for(lambda: len(frames) > 0, timeout=0.2):
                break
        assert frames, (tmp_path / "fusion.log").read_text()
        send(t0, t0 - 1 * ms)  # paired at once (the default policy, preceding): the next tracker frame comes later
        send(t0 + 8 * ms)      # one stamped before it may still come: released by the flush timer (max_wait)

        def tested():
            return [m for _, m in list(frames) if to_ns(m.header.stamp) >= t0]

        assert probe.wait_for(lambda: len(tested()) >= 2, timeout=10), (tmp_path / "fusion.log").read_text()
        first, second = tested()
        assert second.seq == first.seq + 1 and not first.tracker_stale and first.tracker_offset == pytest.approx(0.001)
        assert to_ns(second.header.stamp) == t0 + 8 * ms and second.tracker_offset == pytest.approx(0.009)
        client = probe.node.create_client(GetParameters, "/fusion/get_parameters")
        assert client.wait_for_service(timeout_sec=20)
        future = client.call_async(GetParameters.Request(names=["policy", "max_wait"]))
        assert probe.wait_for(future.done, timeout=10)
        values = future.result().values
        assert (values[0].string_value, values[1].double_value) == ("preceding", 0.02)
    finally:
        probe.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
        log.close()
    text = (tmp_path / "fusion.log").read_text()
    assert rc == 0, text
    # warm-up frames sent before the node matched the tracker publisher are released stale (and may
    # not reach the probe either): the counter holds every one the probe saw stale, and no more than were sent
    counts = re.search(r"fusion counters at exit: (\{.*\})", text)
    assert counts, text
    counters = ast.literal_eval(counts[1])  # the warm-up's stamps are 0.5 s before the test's: *_missing too
    fused, stale = counters["fused"], counters["stale"]
    seen_stale = sum(m.tracker_stale for _, m in list(frames))
    assert fused == second.seq + 1 and seen_stale <= stale <= warmups, text
    assert "Traceback" not in text and "FATAL" not in text, text
