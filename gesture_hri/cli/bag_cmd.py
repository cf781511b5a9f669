"""`gesture-hri bag record|play|info`: rosbag2 (MCAP) bags of the live graph (like `ros2 bag`)."""
import json
import sys
import time

from gesture_hri.cli.arg_types import non_negative_float, positive_float
from gesture_hri.errors import print_error

FLUSH_INTERVAL_S = 1.0


def register(subparsers):
    parser = subparsers.add_parser("bag", help="record, play or inspect rosbag2 MCAP bags")
    sub = parser.add_subparsers(dest="bag_command", required=True)
    p = sub.add_parser("record", help="record topics of the live graph into a bag")
    p.add_argument("topics", nargs="*", help="topics to record")
    p.add_argument("-a", "--all", action="store_true", help="record every topic (rediscovered each second)")
    p.add_argument("-o", "--output", required=True, help="bag directory to create")
    p.add_argument("--duration", type=non_negative_float, default=0.0,
                   help="stop after this many seconds (0 = Ctrl-C)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing bag written by gesture_hri (anything else is refused)")
    p.add_argument("--flush-interval", type=positive_float, default=FLUSH_INTERVAL_S, metavar="S",
                   help=f"put the data and metadata.yaml on disk at least every S seconds (default "
                        f"{FLUSH_INTERVAL_S:g}): a killed recorder loses at most the last S seconds")
    p.set_defaults(func=bag_record)
    p = sub.add_parser("play", help="publish the messages of a bag with their recorded timing")
    p.add_argument("bag")
    p.add_argument("-r", "--rate", type=positive_float, default=1.0, help="speed factor")
    p.add_argument("--topics", nargs="*", help="play only these topics")
    p.add_argument("--wait-for-subscribers", type=non_negative_float, default=0.0, metavar="S",
                   help="wait up to S seconds until every played topic has a subscriber")
    p.set_defaults(func=bag_play)
    p = sub.add_parser("info", help="print what a bag holds")
    p.add_argument("bag")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=bag_info_cmd)


def bag_info_cmd(args) -> int:
    from gesture_hri.stream.bag import BagError, bag_info

    try:
        info = bag_info(args.bag)
    except BagError as exc:
        print_error(exc)
        return 1
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"Files:        {info['path']}\nStorage id:   {info['storage']}\n"
          f"Duration:     {info['duration_s']:.3f}s\nMessages:     {info['message_count']}")
    if info["recovered"]:
        print(f"Recovered:    {info['recovered']['messages']} messages from an unfinished MCAP file (no footer: "
              f"its writer did not close it); scan stopped at {info['recovered']['stopped']}")
    print("Topic information:")
    for topic, entry in sorted(info["topics"].items()):
        print(f"  Topic: {topic} | Type: {entry['type']} | Count: {entry['count']}")
    return 0


def bag_record(args) -> int:
    import rclpy

    from gesture_hri.ros.introspection import subscription_qos
    from gesture_hri.ros.parent_watch import start_parent_watch
    from gesture_hri.ros.tool_node import tool_node, wait_for_topics
    from gesture_hri.stream.bag import BagError, BagWriter

    if not args.topics and not args.all:
        print("error: name topics to record, or --all", file=sys.stderr)
        return 2
    try:
        # Written in place (not renamed at the end), flushed chunk by chunk: survives a kill.
        writer = BagWriter(args.output, overwrite=args.overwrite, atomic=False,
                           flush_interval_s=args.flush_interval, tool="gesture-hri bag record")
    except BagError as exc:
        print_error(exc)
        return 1
    start_parent_watch(log=lambda text: print(text, file=sys.stderr, flush=True))  # run_pipeline.sh --record
    with tool_node("gesture_hri_bag_record") as node, writer as bag:
        subscriptions = {}
        counts = {}
        skipped = set()

        def subscribe_new():
            if args.all:
                graph = {t: types[0] for t, types in node.get_topic_names_and_types()
                         if node.count_publishers(t) > 0}
            else:
                graph = wait_for_topics(node, args.topics, timeout=0.0)
            for topic, msgtype in graph.items():
                if topic in subscriptions or topic in skipped or topic in ("/rosout", "/parameter_events"):
                    continue
                try:
                    bag.add_topic(topic, msgtype)
                except BagError as exc:
                    skipped.add(topic)
                    print(f"skipping {topic}: {exc}", file=sys.stderr)
                    continue
                counts[topic] = 0

                def on_raw(data, topic=topic):
                    bag.write(topic, time.time_ns(), data)
                    counts[topic] += 1

                from gesture_hri.ros.introspection import message_class

                subscriptions[topic] = node.create_subscription(
                    message_class(msgtype), topic, on_raw, subscription_qos(node, topic), raw=True)
                print(f"recording {topic} [{msgtype}]", file=sys.stderr, flush=True)

        start = time.monotonic()
        next_discovery = start
        try:
            while rclpy.ok() and (not args.duration or time.monotonic() - start < args.duration):
                if time.monotonic() >= next_discovery:
                    subscribe_new()
                    next_discovery += 1.0
                rclpy.spin_once(node, timeout_sec=0.05)
                bag.flush_if_due()
        except KeyboardInterrupt:
            pass
        missing = [t for t in args.topics if t not in subscriptions]
        for topic, count in sorted(counts.items()):
            print(f"{topic}: {count} messages", file=sys.stderr)
        if missing:
            print(f"warning: never saw a publisher of {', '.join(missing)}", file=sys.stderr)
    return 0


def bag_play(args) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from gesture_hri.replay import ReplayClock, sleep_until
    from gesture_hri.ros.introspection import message_class
    from gesture_hri.ros.tool_node import tool_node
    from gesture_hri.stream.bag import BagError, bag_info, read_messages

    try:
        info = bag_info(args.bag)
    except BagError as exc:
        print_error(exc)
        return 1
    missing = sorted(set(args.topics or ()) - set(info["topics"]))
    if missing:
        print(f"error: {args.bag}: no topic {', '.join(missing)} in the bag (it holds {', '.join(info['topics'])})",
              file=sys.stderr)
        return 1
    topics = {t: e["type"] for t, e in info["topics"].items() if not args.topics or t in args.topics}
    # Reliable publishers match both reliable and best-effort subscribers.
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    with tool_node("gesture_hri_bag_play") as node:
        publishers = {t: node.create_publisher(message_class(m), t, qos) for t, m in topics.items()}
        if args.wait_for_subscribers:
            deadline = time.monotonic() + args.wait_for_subscribers
            while time.monotonic() < deadline and not all(p.get_subscription_count() for p in publishers.values()):
                rclpy.spin_once(node, timeout_sec=0.1)
        clock = ReplayClock(info["start_ns"], time.time_ns() + 200_000_000, args.rate)
        played = 0
        try:
            for message in read_messages(args.bag, topics=list(topics), deserialize=False):
                # Ctrl-C or TERM (rclpy's handlers shut the context down): stop between messages, at any rate
                if not sleep_until(clock.due_ns(message.timestamp), stop=lambda: not rclpy.ok()):
                    break
                try:
                    publishers[message.topic].publish(message.data)
                except Exception:  # noqa: BLE001 - the context shut down between the check and the publish
                    if rclpy.ok():
                        raise
                    break
                played += 1
        except KeyboardInterrupt:
            pass
        except BagError as exc:
            print_error(exc)
            return 1
        if rclpy.ok():
            time.sleep(0.5)  # let reliable transports deliver the tail
        print(f"played {played} messages", file=sys.stderr)
    return 0
