"""Decision node: thresholded gesture decisions (the paper's rule, with early commit of dynamic gestures).

Subscribes ``/gesture/static_scores`` and ``/gesture/dynamic_scores``
(GestureScores, reliable), ``/segment/events`` (reliable: block starts, ends and
aborts give the rule's motion check, `MotionGate`) and ``/motion/state`` (sensor
QoS: its stamps are the stream's clock for the end-pose dwell, so a bag replayed
at any rate decides as at real time); publishes ``/gesture/decision`` (GestureDecision,
reliable) stamped with the frame that triggered it. The rule is
:class:`gesture_hri.online.decision.DecisionRule`; its thresholds (tau_static,
tau_dynamic, tau_early, early_frames, min_early_frames, early_commit,
end_pose_dwell_s) can be changed at run time (`gesture-hri param set decision
tau_static 0.9`); invalid values are refused with the reason. A static sample that
ends a dynamic block waits (at most ``settle_timeout``) for that block's final
scores; after an accepted dynamic gesture it is decided only if the hand stays
still for ``end_pose_dwell_s`` (it may be just the gesture's end pose).
"""
import time

from gesture_hri_msgs.msg import GestureDecision, GestureScores, MotionState, SegmentEvent
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from gesture_hri.online.decision import DecisionParams, DecisionRule, MotionGate
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import from_ns, to_ns

DESCRIPTIONS = {
    "tau_static": "accept a static gesture when its score >= this (motion static)",
    "tau_dynamic": "accept a dynamic gesture when its full-gesture score >= this (at block end)",
    "tau_early": "online score a dynamic class must hold to be committed before the block ends",
    "early_frames": "consecutive frames the same class must hold tau_early for an early commit",
    "min_early_frames": "frames into the block before an early commit is allowed",
    "early_commit": "allow early commits of dynamic gestures",
    "end_pose_dwell_s": "s the hand must stay still before the static sample after an accepted dynamic gesture "
                        "is decided (0: at once)",
}


class Decision(Node):
    def __init__(self):
        super().__init__("decision")
        defaults = DecisionParams().as_dict()
        values = {}
        for name, default in defaults.items():
            range_ = (0.0, 1.0) if name.startswith("tau_") else None
            values[name] = declare(self, name, default, DESCRIPTIONS[name], range_=range_)
        self.rule = DecisionRule(DecisionParams(**values))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.gate = MotionGate()
        self.pub = self.create_publisher(GestureDecision, "gesture/decision", qos.RELIABLE)
        self.create_subscription(GestureScores, "gesture/static_scores", self.on_static, qos.RELIABLE)
        self.create_subscription(GestureScores, "gesture/dynamic_scores", self.on_dynamic, qos.RELIABLE)
        self.create_subscription(SegmentEvent, "segment/events", self.on_event, qos.RELIABLE)
        self.create_subscription(MotionState, "motion/state", self.on_motion, qos.SENSOR)
        self.stream_ns = 0  # newest motion-state stamp: the stream's clock
        self.settle_timeout = declare(self, "settle_timeout", 0.3,
                                      "s a static sample waits for the outcome of the block it ends", read_only=True,
                                      range_=(0.0, 5.0))
        self._waiting: dict[int, tuple[GestureScores, float]] = {}  # segment -> (static scores, deadline)
        self._dwelling: dict[int, GestureScores] = {}  # segment -> static scores waiting out the dwell
        self.create_timer(0.05, self.expire_waiting)
        self.decisions = 0
        self.create_timer(declare(self, "report_period", 10.0, "s between counter reports in the log"), self.report)
        self._reported = None

    def on_set_parameters(self, params):
        values = self.rule.params.as_dict()
        for p in params:
            if p.name in values:
                values[p.name] = p.value
        try:
            new = DecisionParams(**values)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if new != self.rule.params:
            self.get_logger().info(f"decision parameters now {new.as_dict()}")
        self.rule.params = new
        return SetParametersResult(successful=True)

    def on_event(self, msg: SegmentEvent):
        if msg.event == SegmentEvent.DYNAMIC_START:
            if self.gate.event(True, msg.segment_id):
                self.get_logger().warning(f"segment ids restarted at {msg.segment_id} (segmentation restarted?)")
                self.rule.reset()
                self._waiting.clear()
                self._dwelling.clear()
        elif msg.event in (SegmentEvent.DYNAMIC_END, SegmentEvent.DYNAMIC_ABORT):
            self.gate.event(False, msg.segment_id)
            if msg.event == SegmentEvent.DYNAMIC_ABORT:
                self.rule.abort(msg.segment_id)
                self.settle(msg.segment_id)

    def on_static(self, msg: GestureScores):
        k = int(msg.segment_id)
        # the sample ends block k: wait for that block's outcome (its end pose is no new gesture)
        if k >= 1 and self.gate.last_started == k and not self.rule.dynamic_settled(k):
            self._waiting[k] = (msg, time.monotonic() + self.settle_timeout)
            return
        self.decide_static(msg)

    def decide_static(self, msg: GestureScores):
        if self.rule.needs_dwell(msg.segment_id):
            self._dwelling[int(msg.segment_id)] = msg
            return
        d = self.rule.static_scores(msg.segment_id, msg.scores, list(msg.class_names), to_ns(msg.header.stamp),
                                    self.gate.static_ok(msg.segment_id))
        self.publish(d)

    def on_dynamic(self, msg: GestureScores):
        if msg.final and not len(msg.scores):
            self.rule.block_unscored(msg.segment_id)
        else:
            d = self.rule.dynamic_scores(msg.segment_id, msg.scores, list(msg.class_names), to_ns(msg.header.stamp),
                                         msg.elapsed_frames, msg.final,
                                         msg.final or self.gate.dynamic_ok(msg.segment_id))
            self.publish(d)
        if self.rule.dynamic_settled(msg.segment_id):
            self.settle(msg.segment_id)

    def settle(self, segment_id: int):
        """The outcome of block ``segment_id`` is known: decide the static sample waiting on it."""
        waiting = self._waiting.pop(int(segment_id), None)
        if waiting is not None:
            self.decide_static(waiting[0])

    def on_motion(self, msg: MotionState):
        self.stream_ns = max(self.stream_ns, to_ns(msg.header.stamp))
        if self._dwelling:
            self.check_dwelling()

    def check_dwelling(self):
        """Decide the static samples whose hand stayed still for the dwell (stream time); drop those that moved on."""
        for k, msg in list(self._dwelling.items()):
            held_s = (self.stream_ns - to_ns(msg.header.stamp)) * 1e-9
            if not self.gate.static_ok(k):
                del self._dwelling[k]
            elif held_s >= self.rule.params.end_pose_dwell_s:
                del self._dwelling[k]
                self.publish(self.rule.static_scores(k, msg.scores, list(msg.class_names), self.stream_ns, True,
                                                     held_s))

    def expire_waiting(self):
        now = time.monotonic()
        for k in [k for k, (_, deadline) in self._waiting.items() if deadline <= now]:
            self.get_logger().warning(f"no outcome of block {k} within {self.settle_timeout:g} s "
                                      f"(dg_classifier down?): its static sample is decided alone")
            self.settle(k)

    def publish(self, d):
        if d is None:
            return
        msg = GestureDecision()
        msg.header.stamp = from_ns(d.stamp_ns)
        msg.header.frame_id = "hand"
        msg.kind = int(d.kind)
        msg.label = d.label
        msg.score = float(d.score)
        msg.segment_id = int(d.segment_id)
        msg.early = bool(d.early)
        msg.elapsed_frames = int(d.elapsed_frames)
        self.pub.publish(msg)
        self.decisions += 1
        self.get_logger().info(f"decision {d.label} ({d.score:.3f}) segment {d.segment_id}"
                               f"{' early at frame %d' % d.elapsed_frames if d.early else ''}")

    def report(self):
        if self.decisions != self._reported:
            self.get_logger().info(f"decisions published: {self.decisions}")
            self._reported = self.decisions

    def close(self):
        self.get_logger().info(f"decisions published: {self.decisions}")


main = node_entry(Decision)
