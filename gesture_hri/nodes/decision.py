"""Decision node: thresholded gesture decisions (the paper's rule, with early commit of dynamic gestures).

Subscribes ``gesture/static_scores`` and ``gesture/dynamic_scores``
(GestureScores, reliable), ``segment/events`` (reliable: block starts, ends,
aborts and noise blocks give the rule's motion check) and ``motion/state`` (sensor QoS: its stamps
are the stream's clock for the end-pose dwell, so a bag replayed at any rate
decides as at real time); publishes ``gesture/decision`` (GestureDecision,
reliable) stamped with the frame that triggered it. A thin adapter of
:class:`gesture_hri.online.decision_stage.DecisionStage` (the same stage the
offline pipeline runs): the settle wait for a block's outcome, the end-pose dwell
after a classified dynamic block, the check of every incoming message (invalid
ones are dropped, counted by cause and logged throttled by cause). Its
thresholds (tau_static, tau_dynamic, tau_early, early_frames, min_early_frames, min_final_frames,
early_commit, pause_commit, tau_pause, end_pose_dwell_s, new_pose_change, non_gesture_weight) can be
changed at run time (`gesture-hri param set decision tau_static 0.9`); invalid values are refused with the reason.
"""
import time

from gesture_hri_msgs.msg import GestureDecision, GestureScores, MotionState, SegmentEvent
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from gesture_hri.online.decision import RANGES, DecisionParams
from gesture_hri.online.decision_stage import DecisionStage
from gesture_hri.ros import qos, wire
from gesture_hri.ros.bad_input import subscribe_checked
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import to_ns

LOG_THROTTLE_S = 5.0  # at most one log line per cause in this time

DESCRIPTIONS = {
    "tau_static": "accept a static gesture when its score >= this (motion static)",
    "tau_dynamic": "accept a dynamic gesture when its full-gesture score >= this (at block end, or at a pause with "
                   "tau_pause)",
    "tau_early": "online score a dynamic class must hold to be committed before the block ends",
    "early_frames": "consecutive frames the same class must hold tau_early for an early commit",
    "min_early_frames": "frames into the block before an early commit is allowed",
    "early_commit": "allow early commits of dynamic gestures",
    "pause_commit": "decide a dynamic block at a pause of its motion when its classification there (the block as it "
                    "would end at the pause) reaches tau_pause, instead of at its end",
    "tau_pause": "score a block's classification at a pause of its motion must reach (and tau_dynamic) to be "
                 "decided there",
    "end_pose_dwell_s": "s the hand must stay still before the static sample after a classified dynamic block "
                        "(accepted or rejected) is decided (0: at once); an accepted gesture's own end pose is "
                        "never decided",
    "min_final_frames": "frames a dynamic block needs for its full-gesture scores (at a pause or its end) to decide; "
                        "a shorter block (the hand's return after a gesture) counts as rejected",
    "non_gesture_weight": "weight of the non-gesture class NG in a dynamic block's full-gesture scores (at a pause "
                          "or its end) before the top class is taken, the scores renormalised: below 1 fewer "
                          "gestures are taken for transitions and more transitions for gestures (1: the model's "
                          "scores)",
    "new_pose_change": "raw glove units: a static sample whose hand changed shape by this much as it came to rest "
                       "(largest sensor, the segmentation's pose_change) after a rejected block is a new pose and "
                       "needs no end-pose dwell (256: never)",
}


class Decision(Node):
    def __init__(self):
        super().__init__("decision")
        defaults = DecisionParams().as_dict()
        values = {}
        for name, default in defaults.items():
            range_ = RANGES[name][:2] if name in RANGES else None
            values[name] = declare(self, name, default, DESCRIPTIONS[name], range_=range_)
        settle_timeout = declare(self, "settle_timeout", 0.3,
                                 "s a static sample waits for the outcome of the block it ends", read_only=True,
                                 range_=(0.0, 5.0))
        self._loggers: dict = {}  # cause -> child logger
        self.stage = DecisionStage(DecisionParams(**values), settle_timeout, report=self.report_input)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.pub = self.create_publisher(GestureDecision, "gesture/decision", qos.RELIABLE)
        self.wire = wire.Wire(GestureDecision)  # the end of every decision's path: sent serialized
        for msg_type, topic, callback, profile in (
                (GestureScores, "gesture/static_scores", self.on_static, qos.RELIABLE),
                (GestureScores, "gesture/dynamic_scores", self.on_dynamic, qos.RELIABLE),
                (SegmentEvent, "segment/events", self.on_event, qos.RELIABLE),
                (MotionState, "motion/state", self.on_motion, qos.SENSOR)):
            subscribe_checked(self, msg_type, topic, callback, profile, lambda exc, topic=topic: self.stage.drop(
                "malformed", f"a message on {topic} that does not deserialize (truncated?): {exc}"))
        self.create_timer(0.05, lambda: self.publish(self.stage.expire(time.monotonic())))
        self.decisions = 0
        self.create_timer(declare(self, "report_period", 10.0, "s between counter reports in the log"), self.report)
        self._reported = None

    def on_set_parameters(self, params):
        values = self.stage.params.as_dict()
        for p in params:
            if p.name in values:
                values[p.name] = p.value
        try:
            new = DecisionParams(**values)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if new != self.stage.params:
            self.get_logger().info(f"decision parameters now {new.as_dict()}")
        self.stage.params = new
        return SetParametersResult(successful=True)

    def report_input(self, cause: str, message: str):
        """The stage's notice (an invalid input, a settle timeout, a restart), throttled per cause: one child
        logger per cause (rclpy's throttle state is per logger and call site)."""
        if cause not in self._loggers:
            self._loggers[cause] = self.get_logger().get_child(cause)
        self._loggers[cause].warning(message, throttle_duration_sec=LOG_THROTTLE_S)

    def on_event(self, msg: SegmentEvent):
        self.publish(self.stage.segment_event(msg.event, msg.segment_id, msg.pose_change, to_ns(msg.header.stamp)))

    def on_static(self, msg: GestureScores):
        self.on_scores(msg, GestureScores.STATIC)

    def on_dynamic(self, msg: GestureScores):
        self.on_scores(msg, GestureScores.DYNAMIC)

    def on_scores(self, msg: GestureScores, kind: int):
        if msg.kind != kind:
            self.stage.drop("wrong_topic", f"scores of kind {msg.kind} on the {'dynamic' if kind else 'static'} "
                                           f"scores topic")
            return
        self.publish(self.stage.scores(kind, msg.segment_id, msg.scores, msg.class_names, to_ns(msg.header.stamp),
                                       msg.elapsed_frames, msg.final, now=time.monotonic(), pause=msg.pause))

    def on_motion(self, msg: MotionState):
        self.publish(self.stage.tick(to_ns(msg.header.stamp)))

    def publish(self, decisions):
        for d in decisions:
            self.pub.publish(self.wire.pack(
                header=wire.header(d.stamp_ns, "hand"), kind=int(d.kind), label=d.label, score=float(d.score),
                segment_id=int(d.segment_id), early=bool(d.early), elapsed_frames=int(d.elapsed_frames),
                decided_at=wire.stamp(self.get_clock().now().nanoseconds)))
            self.decisions += 1
            self.get_logger().info(f"decision {d.label} ({d.score:.3f}) segment {d.segment_id}"
                                   f"{' early at frame %d' % d.elapsed_frames if d.early else ''}")

    def counters(self) -> str:
        dropped = ", ".join(f"{k} {v}" for k, v in sorted(self.stage.dropped.items())) or "none"
        return (f"decisions published: {self.decisions}; inputs dropped: {dropped}; "
                f"settle timeouts: {self.stage.settle_timeouts}")

    def report(self):
        line = self.counters()
        if line != self._reported:
            self.get_logger().info(line)
            self._reported = line

    def close(self):
        self.get_logger().info(self.counters())


main = node_entry(Decision)
