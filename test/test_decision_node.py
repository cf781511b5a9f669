"""The decision node's end-pose dwell runs on the stream's clock (motion-state stamps), not on wall time."""
import pytest
from gesture_hri_msgs.msg import GestureDecision, GestureScores, MotionState, SegmentEvent
from rclpy.duration import Duration

from gesture_hri.ros import qos
from gesture_hri.ros.time import from_ns

pytestmark = pytest.mark.ros

T0 = 1_700_000_000_000_000_000
MS = 1_000_000


def test_end_pose_dwell_counts_stream_time_and_a_new_block_cancels_it(nodes, probe):
    decisions = probe.collect(GestureDecision, "/gesture/decision", qos.RELIABLE)
    nodes.start("decision", "decision", params={"end_pose_dwell_s": 1.0, "tau_static": 0.5, "tau_dynamic": 0.5, "early_commit": False})
    events = probe.node.create_publisher(SegmentEvent, "/segment/events", qos.RELIABLE)
    static = probe.node.create_publisher(GestureScores, "/gesture/static_scores", qos.RELIABLE)
    dynamic = probe.node.create_publisher(GestureScores, "/gesture/dynamic_scores", qos.RELIABLE)
    states = probe.node.create_publisher(MotionState, "/motion/state", qos.SENSOR)
    assert probe.wait_for(lambda: all(p.get_subscription_count() for p in (events, static, dynamic, states))
                          and probe.node.count_publishers("/gesture/decision"), timeout=20)

    def event(kind, segment, t_ms):
        msg = SegmentEvent(event=kind, segment_id=segment, length=100)
        msg.header.stamp = from_ns(T0 + t_ms * MS)
        events.publish(msg)

    def scores(pub, kind, names, values, segment, t_ms, final=False):
        msg = GestureScores(kind=kind, class_names=names, scores=values, segment_id=segment, elapsed_frames=100,
                            final=final)
        msg.header.stamp = from_ns(T0 + t_ms * MS)
        pub.publish(msg)

    def clock(t_ms):
        msg = MotionState(state=MotionState.STATIC)
        msg.header.stamp = from_ns(T0 + t_ms * MS)
        states.publish(msg)

    def dynamic_gesture_then_its_end_pose(segment, t_ms):
        event(SegmentEvent.DYNAMIC_START, segment, t_ms)
        event(SegmentEvent.DYNAMIC_END, segment, t_ms + 1000)
        # a block's events reach the node before its scores (other topics): wait for the node's acknowledgement
        assert events.wait_for_all_acked(Duration(seconds=5))
        scores(dynamic, GestureScores.DYNAMIC, ["DG1", "DG2"], [0.9, 0.1], segment, t_ms + 1000, final=True)
        scores(static, GestureScores.STATIC, ["SG1", "SG2"], [0.9, 0.1], segment, t_ms + 1000)

    dynamic_gesture_then_its_end_pose(1, 0)
    assert probe.wait_for(lambda: [m.label for _, m in decisions] == ["DG1"], timeout=5)
    clock(1500)  # only 0.5 s of stream time held, however long the wall clock waits (1.5 s here)
    assert not probe.wait_for(lambda: len(decisions) > 1, timeout=1.5), [m.label for _, m in decisions]
    for t in range(1600, 2100, 100):  # 1.0 s of stream time in a fraction of a second of wall time
        clock(t)
    assert probe.wait_for(lambda: [m.label for _, m in decisions] == ["DG1", "SG1"], timeout=5)
    assert decisions[-1][1].header.stamp == from_ns(T0 + 2000 * MS)  # the frame that completed the dwell

    dynamic_gesture_then_its_end_pose(2, 3000)
    assert probe.wait_for(lambda: len(decisions) == 3, timeout=5)
    clock(4300)
    event(SegmentEvent.DYNAMIC_START, 3, 4400)  # the hand moved on: that was only the end pose
    assert events.wait_for_all_acked(Duration(seconds=5))
    for t in range(4500, 6000, 100):
        clock(t)
    # a later gesture whose end pose completes its dwell on later clock stamps: once its SG1 is out, a wrong
    # SG1 of segment 2 (due at stream time 5.0 s) would have come before it
    dynamic_gesture_then_its_end_pose(4, 7000)
    assert probe.wait_for(lambda: len(decisions) >= 4, timeout=5), [m.label for _, m in decisions]
    # 1.1 s after the end pose, repeated until decided: however late the node takes the end pose in
    assert probe.wait_for(lambda: clock(9100) or len(decisions) >= 5, timeout=5), [m.label for _, m in decisions]
    assert [(m.label, m.segment_id) for _, m in decisions] == [("DG1", 1), ("SG1", 1), ("DG1", 2), ("DG1", 4),
                                                              ("SG1", 4)]
    nodes.assert_alive()
