"""A probe process on one host of a multi-host graph (tests and bench/hosts.py; gesture_hri.netns).

A test process cannot subscribe inside another network namespace, so it starts
this probe there and talks to it through pipes:

- ``--feed``: every line read on stdin is a gesture label, published at once as a
  ``/gesture/decision`` (stamped now, ``segment_id`` counting up): an operator
  holding a gesture, as the decision node would publish it;
- ``--watch``: prints one JSON line per event on stdout: ``ready`` (the publisher
  of /tool_pose, iiwa_sim, is matched), ``motion`` (the tool started or
  stopped moving: the iiwa_sim stamp of the first sample that moved / did not),
  ``twist`` (each /servo/twist_cmd as received: its stamp, receive time, non-zero),
  ``decision`` (each /gesture/decision received), ``status`` (each /servo/status code).

Times are wall-clock epoch ns (the hosts share this machine's clock). Ends on SIGINT / TERM or stdin EOF.
"""
import argparse
import json
import signal
import sys
import threading
import time

import numpy as np


def _emit(event: str, **fields) -> None:
    print(json.dumps({"ev": event, **fields}), flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gesture_hri.ros.host_probe", description=__doc__.split("\n")[0])
    parser.add_argument("--feed", action="store_true", help="publish a /gesture/decision per stdin line (label)")
    parser.add_argument("--watch", action="store_true", help="print robot-side events as JSON lines")
    args = parser.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from gesture_hri_msgs.msg import GestureDecision, ServoStatus
    from rclpy.signals import SignalHandlerOptions

    from gesture_hri.pipeline.summary import MOTION_EPS_M, MOTION_EPS_RAD
    from gesture_hri.ros import qos
    from gesture_hri.ros.node_main import loopback_default
    from gesture_hri.ros.time import from_ns, to_ns

    loopback_default()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *a: stop.set())
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    node = rclpy.create_node("host_probe", start_parameter_services=False)
    state = {"last": None, "moving": False, "ready": False}

    def on_tool(m):
        p, o = m.pose.position, m.pose.orientation
        pose = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
        last, state["last"] = state["last"], pose
        if last is None:
            return
        turn = 2 * np.arccos(min(abs(float(np.dot(pose[3:], last[3:]))), 1.0))
        moving = bool(np.linalg.norm(pose[:3] - last[:3]) > MOTION_EPS_M or turn > MOTION_EPS_RAD)
        if moving != state["moving"]:
            state["moving"] = moving
            _emit("motion", moving=moving, stamp=to_ns(m.header.stamp), rx=time.time_ns(), z=float(p.z))

    def on_twist(m):
        v, w = m.twist.linear, m.twist.angular
        _emit("twist", stamp=to_ns(m.header.stamp), rx=time.time_ns(),
              nonzero=any(x != 0.0 for x in (v.x, v.y, v.z, w.x, w.y, w.z)))

    if args.watch:
        node.create_subscription(PoseStamped, "/tool_pose", on_tool, qos.SENSOR)
        node.create_subscription(TwistStamped, "/servo/twist_cmd", on_twist, qos.RELIABLE)
        node.create_subscription(ServoStatus, "/servo/status",
                                 lambda m: _emit("status", code=int(m.code), rx=time.time_ns()), qos.RELIABLE)
    node.create_subscription(GestureDecision, "/gesture/decision",
                             lambda m: _emit("decision", label=m.label, id=int(m.segment_id),
                                             stamp=to_ns(m.header.stamp), rx=time.time_ns()), qos.RELIABLE)
    if args.feed:
        pub = node.create_publisher(GestureDecision, "/gesture/decision", qos.RELIABLE)
        counter = {"n": 0}

        def read_stdin():
            for line in sys.stdin:
                label = line.strip()
                if label:
                    now = time.time_ns()
                    msg = GestureDecision(label=label, kind=GestureDecision.STATIC, score=1.0,
                                          segment_id=counter["n"])
                    msg.header.stamp = msg.decided_at = from_ns(now)
                    pub.publish(msg)
                    _emit("fed", label=label, id=counter["n"], stamp=now)
                    counter["n"] += 1
            stop.set()

        threading.Thread(target=read_stdin, daemon=True).start()
    try:
        while not stop.is_set():
            rclpy.spin_once(node, timeout_sec=0.02)
            if args.watch and not state["ready"] and node.count_publishers("/tool_pose"):
                state["ready"] = True
                _emit("ready", rx=time.time_ns())
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
