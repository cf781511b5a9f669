"""`gesture-hri topic list|echo|hz`: inspect topics of the live graph (like `ros2 topic`)."""
import collections
import json
import sys
import time

import yaml

from gesture_hri.cli.arg_types import int_at_least, non_negative_float, non_negative_int


def register(subparsers):
    parser = subparsers.add_parser("topic", help="list, echo or measure topics of the live graph")
    sub = parser.add_subparsers(dest="topic_command", required=True)
    p = sub.add_parser("list", help="list topics and their types")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--wait", type=non_negative_float, default=2.0, help="seconds of discovery before listing")
    p.set_defaults(func=topic_list)
    p = sub.add_parser("echo", help="print messages of a topic")
    p.add_argument("topic")
    p.add_argument("-n", "--count", type=non_negative_int, default=0,
                   help="stop after N messages (0 = until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per line instead of YAML")
    p.add_argument("--timeout", type=non_negative_float, default=0.0,
                   help="give up after this many seconds (0 = never)")
    p.set_defaults(func=topic_echo)
    p = sub.add_parser("hz", help="print the publishing rate of a topic")
    p.add_argument("topic")
    p.add_argument("--window", type=int_at_least(2), default=500, help="messages in the rate window (>= 2)")
    p.add_argument("--duration", type=non_negative_float, default=0.0,
                   help="measure for this many seconds from the first message (0 = never stop)")
    p.add_argument("--timeout", type=non_negative_float, default=0.0,
                   help="give up after this many seconds without the topic or its first message (0 = never)")
    p.set_defaults(func=topic_hz)


def topic_list(args) -> int:
    from gesture_hri.ros.tool_node import tool_node
    import rclpy

    with tool_node("gesture_hri_topic_list") as node:
        end = time.monotonic() + args.wait
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        for name, types in sorted(node.get_topic_names_and_types()):
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _subscribe(node, topic, callback, timeout):
    from gesture_hri.ros.introspection import message_class, subscription_qos
    from gesture_hri.ros.tool_node import wait_for_topics

    found = wait_for_topics(node, [topic], timeout=timeout or 1e9)
    if topic not in found:
        print(f"topic {topic} has no publisher", file=sys.stderr)
        return None
    return node.create_subscription(message_class(found[topic]), topic, callback, subscription_qos(node, topic))


def topic_echo(args) -> int:
    import rclpy

    from gesture_hri.ros.introspection import message_to_data
    from gesture_hri.ros.tool_node import tool_node

    received = [0]

    def on_message(msg):
        data = message_to_data(msg)
        if args.json:
            print(json.dumps(data), flush=True)
        else:
            print(yaml.safe_dump(data, sort_keys=False, default_flow_style=None).rstrip() + "\n---", flush=True)
        received[0] += 1

    with tool_node("gesture_hri_topic_echo") as node:
        if _subscribe(node, args.topic, on_message, args.timeout) is None:
            return 1
        deadline = time.monotonic() + args.timeout if args.timeout else float("inf")
        while rclpy.ok() and (not args.count or received[0] < args.count) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    return 0 if (not args.count or received[0] >= args.count) else 1


def topic_hz(args) -> int:
    import rclpy

    from gesture_hri.ros.tool_node import tool_node

    stamps = collections.deque(maxlen=args.window)

    def on_message(_msg):
        stamps.append(time.monotonic())

    def report():
        periods = [b - a for a, b in zip(stamps, list(stamps)[1:])]
        mean = sum(periods) / len(periods)
        std = (sum((p - mean) ** 2 for p in periods) / len(periods)) ** 0.5
        print(f"average rate: {1 / mean:.3f}\n\tmin: {min(periods):.4f}s max: {max(periods):.4f}s "
              f"std dev: {std:.5f}s window: {len(stamps)}", flush=True)

    with tool_node("gesture_hri_topic_hz") as node:
        deadline = time.monotonic() + args.timeout if args.timeout else float("inf")
        if _subscribe(node, args.topic, on_message, args.timeout) is None:
            return 1
        # the measurement starts at the first message: a subscription is matched to its publisher some time after
        # the topic is seen (seconds on a loaded machine), which must not eat the duration
        while rclpy.ok() and not stamps and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        if not stamps:
            print(f"no message on {args.topic} in {args.timeout:g} s", file=sys.stderr)
            return 1
        start = stamps[0]
        next_report, last_report = start + 1.0, start
        while rclpy.ok() and (not args.duration or time.monotonic() - start < args.duration):
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_report and len(stamps) > 1:
                report()
                last_report, next_report = time.monotonic(), next_report + 1.0
        if len(stamps) > 1 and time.monotonic() - last_report > 0.5:  # the end of the duration's last second
            report()
    return 0
