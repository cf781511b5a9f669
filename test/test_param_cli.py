"""`gesture-hri param get|set` against a running decision node: thresholds change without a restart."""
import subprocess
import sys
import time

import pytest
from gesture_hri_msgs.msg import GestureDecision, GestureScores

from gesture_hri.online.params_file import read_node_parameters
from gesture_hri.ros import qos
from gesture_hri.ros.graph import REPO, ros_env
from gesture_hri.ros.time import from_ns

pytestmark = pytest.mark.ros


def param(domain_id, *args, timeout=8.0):
    cmd = [sys.executable, "-m", "gesture_hri.cli.main", "param", *args, "--timeout", str(timeout)]
    return subprocess.run(cmd, env=ros_env(domain_id), cwd=REPO, capture_output=True, text=True, timeout=60)


def test_tau_static_set_at_run_time_takes_effect(nodes, probe, domain_id):
    decisions = probe.collect(GestureDecision, "/gesture/decision", qos.RELIABLE)
    nodes.start("decision", "decision", "--params-file", str(REPO / "params/decision.yaml"))
    scores_pub = probe.node.create_publisher(GestureScores, "/gesture/static_scores", qos.RELIABLE)
    assert probe.wait_for(lambda: scores_pub.get_subscription_count()
                          and probe.node.count_publishers("/gesture/decision"), timeout=20)

    def static_sample(segment_id, score=0.9):
        msg = GestureScores(kind=GestureScores.STATIC, class_names=["SG1", "SG2"], scores=[score, 1 - score],
                            segment_id=segment_id, elapsed_frames=1)
        msg.header.stamp = from_ns(time.time_ns())
        scores_pub.publish(msg)

    # our publisher can see the node's subscription before the node has matched it (a sample sent then is
    # lost), and the node's decision publisher may not have matched our subscription yet (a decision sent
    # then is lost; a segment is decided once): fresh segments until a decision comes back
    def decided(segment_id):
        return [m for _, m in list(decisions) if m.segment_id == segment_id]

    for segment in range(101, 111):
        static_sample(segment)
        if probe.wait_for(lambda: decided(segment), timeout=2):
            break
    assert decided(segment) and decided(segment)[0].label == "SG1", [m.segment_id for _, m in decisions]

    shipped = float(read_node_parameters(REPO / "params/decision.yaml", "decision")["tau_static"])
    assert shipped < 0.9
    got = param(domain_id, "get", "decision", "tau_static")
    assert got.returncode == 0 and float(got.stdout.strip()) == pytest.approx(shipped), got
    done = param(domain_id, "set", "decision", "tau_static", "0.95")
    assert done.returncode == 0, done.stdout + done.stderr
    assert float(param(domain_id, "get", "/decision", "tau_static").stdout.strip()) == pytest.approx(0.95)
    static_sample(2)  # 0.9 < 0.95 now: no decision
    static_sample(3, score=0.97)  # same topic, after it: had sample 2 been accepted, its decision came first
    assert probe.wait_for(lambda: decided(3), timeout=5)
    assert [m.segment_id for _, m in decisions if m.segment_id < 100] == [3]

    refused = param(domain_id, "set", "decision", "tau_static", "1.5")
    assert refused.returncode == 1 and "refused" in refused.stderr, refused.stderr
    assert float(param(domain_id, "get", "decision", "tau_static").stdout.strip()) == pytest.approx(0.95)
    as_double = param(domain_id, "set", "decision", "tau_static", "1")  # YAML int for a double parameter
    assert as_double.returncode == 0, as_double.stderr
    assert float(param(domain_id, "get", "decision", "tau_static").stdout.strip()) == pytest.approx(1.0)
    missing = param(domain_id, "get", "no_such_node", "tau_static", timeout=2.0)  # (waits the whole timeout)
    assert missing.returncode == 1 and "not available" in missing.stderr
    for bad in (("set", "decision", "tau_static", "[1,"), ("get", "bad name!", "x")):  # one line, no traceback
        proc = param(domain_id, *bad, timeout=2.0)
        assert proc.returncode == 1 and proc.stderr.startswith("gesture-hri param: error: "), proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    nodes.assert_alive()
