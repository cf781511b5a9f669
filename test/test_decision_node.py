"""The decision node's end-pose dwell runs on the stream's clock (motion-state stamps), not on wall time; a new
hand shape needs none."""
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

    def scores(pub, kind, names, values, segment, t_ms, final=False, pause=False):
        msg = GestureScores(kind=kind, class_names=names, scores=values, segment_id=segment, elapsed_frames=100,
                            final=final, pause=pause)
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

    def seen():  # for a failure's message: the decisions so far and the node's log (its drop counters)
        return [m.label for _, m in decisions], nodes.log("decision")[-3000:]

    dynamic_gesture_then_its_end_pose(1, 0)
    assert probe.wait_for(lambda: [m.label for _, m in decisions] == ["DG1"], timeout=5), seen()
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
    # After a rejected block, a sample whose hand changed shape as it came to rest (the segmentation's
    # pose_change) is a new pose: decided at once, with no clock stamp after it.
    event(SegmentEvent.DYNAMIC_START, 5, 10000)
    event(SegmentEvent.DYNAMIC_END, 5, 11000)
    sample = SegmentEvent(event=SegmentEvent.STATIC_SAMPLE, segment_id=5, length=100, pose_change=60.0)
    sample.header.stamp = from_ns(T0 + 11000 * MS)
    events.publish(sample)
    assert events.wait_for_all_acked(Duration(seconds=5))
    scores(dynamic, GestureScores.DYNAMIC, ["DG1", "NG"], [0.1, 0.9], 5, 11000, final=True)  # rejected: NG
    scores(static, GestureScores.STATIC, ["SG1", "SG2"], [0.9, 0.1], 5, 11000)
    assert probe.wait_for(lambda: len(decisions) >= 6, timeout=5), [m.label for _, m in decisions]
    assert [(m.label, m.segment_id) for _, m in decisions][5:] == [("SG1", 5)]
    assert decisions[-1][1].header.stamp == from_ns(T0 + 11000 * MS)  # the sample's own stamp: no dwell
    # A block confident at a pause of its motion is decided there (tau_pause 0.8 by default), before its end;
    # its final adds nothing.
    event(SegmentEvent.DYNAMIC_START, 6, 12000)
    assert events.wait_for_all_acked(Duration(seconds=5))
    scores(dynamic, GestureScores.DYNAMIC, ["DG1", "DG2"], [0.95, 0.05], 6, 12500, pause=True)
    assert probe.wait_for(lambda: len(decisions) >= 7, timeout=5), [m.label for _, m in decisions]
    assert (decisions[-1][1].label, decisions[-1][1].segment_id) == ("DG1", 6)
    assert decisions[-1][1].header.stamp == from_ns(T0 + 12500 * MS)
    event(SegmentEvent.DYNAMIC_END, 6, 13000)
    sample = SegmentEvent(event=SegmentEvent.STATIC_SAMPLE, segment_id=6, length=100, pose_change=3.0)
    sample.header.stamp = from_ns(T0 + 13000 * MS)
    events.publish(sample)  # the pose the gesture ended in (no shape change)
    assert events.wait_for_all_acked(Duration(seconds=5))
    scores(dynamic, GestureScores.DYNAMIC, ["DG1", "DG2"], [0.05, 0.95], 6, 13000, final=True)
    scores(static, GestureScores.STATIC, ["SG2", "SG1"], [0.9, 0.1], 6, 13000)  # its end pose: no command
    assert dynamic.wait_for_all_acked(Duration(seconds=5)) and static.wait_for_all_acked(Duration(seconds=5))
    for t in range(13100, 15000, 100):
        clock(t)
    assert not probe.wait_for(lambda: len(decisions) > 7, timeout=1.0), [m.label for _, m in decisions]
    nodes.assert_alive()


BAD_STATIC = {  # cause -> (class names, scores, kind)
    "length_mismatch": (["SG1", "SG2"], [0.5, 0.3, 0.2], GestureScores.STATIC),
    "empty": ([], [], GestureScores.STATIC),
    "not_finite": (["SG1", "SG2"], [float("nan"), 0.5], GestureScores.STATIC),
    "unknown_label": (["SG1", "SG99"], [0.9, 0.1], GestureScores.STATIC),
    "wrong_topic": (["DG1", "DG2"], [0.9, 0.1], GestureScores.DYNAMIC),
}
BAD_DYNAMIC = {
    "length_mismatch": (["DG1"], [0.9, 0.1], False),
    "empty": (["DG1", "DG2"], [], False),  # empty scores are only an unscored block's final
    "not_finite": (["DG1", "DG2"], [float("inf"), 0.0], True),
    "unknown_label": (["SG1", "SG2"], [0.9, 0.1], True),
}
N_BAD = 8  # of each: 5 per round on the static topic, 40 + 1 in all, within the reliable history of 50


def test_bad_score_messages_are_dropped_counted_and_logged_throttled_and_the_node_carries_on(nodes, probe):
    decisions = probe.collect(GestureDecision, "/gesture/decision", qos.RELIABLE)
    nodes.start("decision", "decision", params={"tau_static": 0.5, "tau_dynamic": 0.5, "early_commit": False})
    static = probe.node.create_publisher(GestureScores, "/gesture/static_scores", qos.RELIABLE)
    dynamic = probe.node.create_publisher(GestureScores, "/gesture/dynamic_scores", qos.RELIABLE)
    events = probe.node.create_publisher(SegmentEvent, "/segment/events", qos.RELIABLE)
    assert probe.wait_for(lambda: all(p.get_subscription_count() for p in (static, dynamic, events))
                          and probe.node.count_publishers("/gesture/decision"), timeout=20)

    def scores(pub, kind, names, values, segment, final=False):
        msg = GestureScores(kind=kind, class_names=names, scores=values, segment_id=segment, elapsed_frames=80,
                            final=final)
        msg.header.stamp = from_ns(T0 + segment * 1000 * MS)
        pub.publish(msg)

    def good(static_segment, dynamic_segment):  # decided at once whatever order the two topics deliver them in
        scores(static, GestureScores.STATIC, ["SG1", "SG2"], [0.2, 0.8], static_segment)
        scores(dynamic, GestureScores.DYNAMIC, ["DG1", "DG2", "NG"], [0.1, 0.8, 0.1], dynamic_segment, final=True)

    # both topics delivered both ways before the bad messages. Our publishers can see the node's subscriptions
    # before the node has matched them (a sample sent then is lost), and the node's decision publisher may not
    # have matched our subscription yet (a decision sent then is lost, and a segment is decided at most once per
    # kind): send fresh segments until both of a pair are received
    def received(*decided):
        return set(decided) <= {(m.label, m.segment_id) for _, m in decisions}

    for attempt in range(10):
        segment = 100 + 2 * attempt
        good(segment, segment + 1)
        if probe.wait_for(lambda: received(("SG2", segment), ("DG2", segment + 1)), timeout=2):
            break
    assert received(("SG2", segment), ("DG2", segment + 1)), decisions
    before = len(decisions)
    # the burst below must fit the reliable history (KEEP_LAST 50, writer and reader) with what is not yet
    # acknowledged: with 50 on the static topic after the warm-up, a loaded node lost the first one
    assert all(p.wait_for_all_acked(Duration(seconds=10)) for p in (static, dynamic, events))
    for _ in range(N_BAD):
        for names, values, kind in BAD_STATIC.values():
            scores(static, kind, names, values, 0)
        for names, values, final in BAD_DYNAMIC.values():
            scores(dynamic, GestureScores.DYNAMIC, names, values, 1, final)
        events.publish(SegmentEvent(event=9, segment_id=1))
    good(7, 8)  # after them on the same topics, which keep their order
    assert probe.wait_for(lambda: len(decisions) == before + 2, timeout=10), decisions
    assert [(m.label, m.segment_id) for _, m in decisions[before:]] in ([("SG2", 7), ("DG2", 8)],
                                                                        [("DG2", 8), ("SG2", 7)])
    nodes.assert_alive()
    assert nodes.stop("decision") == 0
    log = nodes.log("decision")
    exit_line = [line for line in log.splitlines() if "inputs dropped:" in line][-1]
    for cause in set(BAD_STATIC) | set(BAD_DYNAMIC) | {"bad_event"}:
        lines = [line for line in log.splitlines() if f"decision.{cause}]" in line]
        assert 1 <= len(lines) <= 3, (cause, lines)  # throttled per cause: not one line per message
        assert f"{cause} " in exit_line, exit_line  # counted
    assert f"length_mismatch {2 * N_BAD}" in exit_line and f"bad_event {N_BAD}" in exit_line, exit_line
