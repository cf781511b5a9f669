"""`gesture-hri pipeline nodes|monitor|summary`: the Python side of scripts/run_pipeline.sh.

- ``nodes``: the command line of every node of params/pipeline.yaml, one per line
  (``NAME<TAB>ARG<TAB>ARG...``), for the script to start (``--composed``: one line per
  group, ``gesture-hri run-group``, in place of its nodes);
- ``monitor``: waits until every expected endpoint of the graph is matched, picks
  the replay's common ``start_at`` (written to ``<run-dir>/ready.json``), records
  what the summary needs until the replay is over (or TERM / Ctrl-C), then saves
  the final scene (iiwa_sim's /save_image), ``record.json``, ``summary.json``,
  ``summary.txt`` and ``trajectory.png`` in the run directory and prints the summary;
- ``summary``: re-renders the summary and plot of a recorded run.
"""
import json
import sys
import time
from pathlib import Path

from gesture_hri.atomic_io import write_text_atomic
from gesture_hri.cli.arg_types import non_negative_float, positive_float
from gesture_hri.errors import print_error

READY_FILE = "ready.json"
VIDEO_PERIOD_NS = 100_000_000
"""Joint states and object poses are recorded every 0.1 s (sensor time): the run video's frames."""
FAILURE_FILE = "failure.txt"


def register(subparsers):
    parser = subparsers.add_parser("pipeline", help="helpers of scripts/run_pipeline.sh (node list, run monitor)")
    sub = parser.add_subparsers(dest="pipeline_command", required=True)
    p = sub.add_parser("nodes", help="print the command line of each node of the pipeline file")
    p.add_argument("--pipeline", default=None, help="pipeline file (default params/pipeline.yaml)")
    p.add_argument("--models", default="models", help="models directory for the nodes marked `models: true`")
    p.add_argument("--drivers", action="store_true", help="list the drivers instead of the graph's nodes")
    p.add_argument("--composed", action="store_true",
                   help="one `gesture-hri run-group` line per group of the pipeline file instead of its nodes")
    p.add_argument("--operator", action="store_true", help="list the operator node instead of the graph's nodes")
    p.add_argument("--perfect", action="store_true", help="without the recognition nodes (perfect recognition)")
    p.add_argument("--task", default=None, help="operator task script: its task_manager parameters are applied")
    p.add_argument("--set", action="append", default=[], metavar="NODE:NAME:=VALUE",
                   help="extra parameter of one node (repeatable)")
    p.set_defaults(func=nodes_cmd)
    p = sub.add_parser("monitor", help="wait for the graph, record the run, write the summary")
    p.add_argument("--pipeline", default=None, help="pipeline file (default params/pipeline.yaml)")
    p.add_argument("--run-dir", required=True)
    p.add_argument("--bag", default=None, help="the bag the drivers replay (duration, frame count)")
    p.add_argument("--rate", type=positive_float, default=1.0)
    p.add_argument("--live", action="store_true", help="no replay: record until TERM / Ctrl-C")
    p.add_argument("--operator", default=None, metavar="TASK",
                   help="the simulated operator performs TASK: record until it reports the task done")
    p.add_argument("--perfect", action="store_true",
                   help="with --operator: perfect recognition (the operator decides; no recognition nodes)")
    p.add_argument("--max-duration", type=positive_float, default=900.0,
                   help="s; with --operator: stop recording after this long even if the task is not done")
    p.add_argument("--start-delay", type=non_negative_float, default=5.0,
                   help="s from the graph being up to the replay's first frame (driver start-up; with "
                        "--start-drivers only the start time's delivery)")
    p.add_argument("--start-drivers", action="store_true",
                   help="the drivers run already and wait for the start (their wait_for_start): wait until they are "
                        "matched too, then send the start time on /replay/start")
    p.add_argument("--recorder", default=None, metavar="NODE",
                   help="with --start-drivers: a recorder (node NODE, `gesture-hri bag record`) records the replayed "
                        "topics: wait until it subscribes to them too")
    p.add_argument("--ready-timeout", type=positive_float, default=90.0, help="s to wait for the graph to come up")
    p.add_argument("--settle", type=non_negative_float, default=2.0, help="s recorded after the replay's last frame")
    p.add_argument("--no-image", action="store_true", help="do not save the final scene image")
    p.add_argument("--no-plot", action="store_true", help="do not plot the trajectory")
    p.add_argument("--no-video", action="store_true",
                   help="with --operator: no run video (the 1280 x 720 final scene and the task timeline are kept)")
    p.set_defaults(func=monitor_cmd)
    p = sub.add_parser("summary", help="print (and re-plot) the summary of a run directory")
    p.add_argument("run_dir")
    p.add_argument("--plot", action="store_true", help="re-draw trajectory.png")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=summary_cmd)


def parse_overrides(items) -> dict:
    """``["task_manager:jog_hold_time:=2.0", ...]`` -> ``{"task_manager": {"jog_hold_time": "2.0"}}``."""
    out = {}
    for item in items:
        node, sep, rest = item.partition(":")
        name, sep2, value = rest.partition(":=")
        if not (sep and sep2 and node and name):
            raise ValueError(f"--set {item!r}: expected NODE:NAME:=VALUE")
        out.setdefault(node, {})[name] = value
    return out


def nodes_cmd(args) -> int:
    from gesture_hri.pipeline.config import PipelineConfigError, load_pipeline

    from gesture_hri.operator.task import load_task

    try:
        config = graph_of(load_pipeline(args.pipeline), args.perfect, args.operator)
        overrides = parse_overrides(args.set)
        task = load_task(args.task) if args.task else None  # TaskScriptError is a ValueError
    except (PipelineConfigError, ValueError) as exc:
        print_error(exc)
        return 2
    for name, value in (task.task_manager.items() if task else ()):  # an explicit --set wins
        overrides.setdefault("task_manager", {}).setdefault(name, str(value))
    specs = (config.operator,) if args.operator else config.drivers if args.drivers else \
        config.processes(composed=args.composed)
    known = config.nodes + config.drivers + ((config.operator,) if config.operator else ())
    unknown = set(overrides) - {s.name for s in known}
    if unknown:
        print(f"error: --set names node(s) not in {config.source}: {sorted(unknown)}", file=sys.stderr)
        return 2
    for spec in specs:
        print("\t".join([spec.name, *spec.command(args.models, overrides)]))
    return 0


def graph_of(config, perfect: bool, operator: bool):
    """The pipeline as run: without the recognition nodes for perfect recognition; an operator run needs
    the file's operator entry."""
    from gesture_hri.pipeline.config import PipelineConfigError

    if operator and config.operator is None:
        raise PipelineConfigError(f"{config.source} has no operator entry")
    return config.without_recognition() if perfect else config


def summary_cmd(args) -> int:
    from gesture_hri.pipeline.plots import plot_run
    from gesture_hri.pipeline.summary import RunRecord, format_summary, summarize

    run_dir = Path(args.run_dir)
    record = RunRecord.load(run_dir / "record.json")
    summary = summarize(record)
    if args.plot:
        plot_run(record, run_dir / "trajectory.png")
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


def missing_endpoints(node, expected) -> list[str]:
    """The (node, pub/sub, topic) endpoints of ``expected`` that discovery has not shown yet."""
    missing = []
    for name, kind, topic in expected:
        infos = node.get_publishers_info_by_topic(topic) if kind == "pub" else \
            node.get_subscriptions_info_by_topic(topic)
        if not any(i.node_name == name for i in infos):
            missing.append(f"{name} {'publishes' if kind == 'pub' else 'subscribes to'} {topic}")
    return missing


def monitor_cmd(args) -> int:
    import signal

    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from gesture_hri_msgs.msg import GestureDecision, GroundTruth, HandFrame, ServoStatus, TaskState
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, String

    from gesture_hri.robot.scene import BREAKFAST

    from gesture_hri.pipeline.config import PipelineConfigError, load_pipeline
    from gesture_hri.pipeline.summary import DecisionRecord, RunRecord
    from gesture_hri.ros import qos
    from gesture_hri.ros.bad_input import subscribe_checked
    from gesture_hri.ros.node_main import executor_kind, freeze_start_up_objects, loopback_default, make_executor
    from gesture_hri.ros.parent_watch import start_parent_watch
    from gesture_hri.ros.time import from_ns, to_ns

    run_dir = Path(args.run_dir)
    try:
        config = load_pipeline(args.pipeline)
    except PipelineConfigError as exc:
        print_error(exc)
        return 2
    duration_s, expected_frames = 0.0, 0
    if args.bag:
        from gesture_hri.stream.bag import BagError, bag_info

        try:
            info = bag_info(args.bag)
        except BagError as exc:
            print_error(exc)
            return 2
        duration_s = info["duration_s"]
        expected_frames = info["topics"].get("/glove/raw", {}).get("count", 0)
    elif not (args.live or args.operator):
        print("error: give --bag (the replayed bag), --operator or --live", file=sys.stderr)
        return 2
    if args.start_drivers and (args.live or args.operator or not args.bag):
        print("error: --start-drivers is for a replay (--bag), not --live or --operator", file=sys.stderr)
        return 2
    if args.recorder and not args.start_drivers:
        print("error: --recorder needs --start-drivers", file=sys.stderr)
        return 2
    run_dir.mkdir(parents=True, exist_ok=True)  # once the arguments are known to be right
    try:
        config = graph_of(config, args.perfect, bool(args.operator))
    except PipelineConfigError as exc:
        print_error(exc)
        return 2
    inputs = (config.operator,) if args.operator else config.drivers

    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True

    loopback_default()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    start_parent_watch(log=lambda text: print(f"[monitor] {text}", flush=True))  # SIGINT when the script dies
    node = rclpy.create_node("pipeline_monitor", start_parameter_services=False)
    # one executor for the whole run (rclpy.spin_once(node) would add and remove the node at every call)
    executor = make_executor(executor_kind())
    executor.add_node(node)
    source = f"bag {args.bag}" if args.bag else f"operator, task {args.operator}" + (
        " (perfect recognition)" if args.perfect else "") if args.operator else "live input"
    record = RunRecord(rate=args.rate, source=source, expected_frames=expected_frames)

    def on_truth(m):
        record.truth_stamps_ns.append(to_ns(m.header.stamp))
        record.truth_phase.append(int(m.phase))
        record.truth_label.append(m.label)
        record.truth_index.append(int(m.gesture_index))

    def on_decision(m):
        record.decisions.append(DecisionRecord(time.time_ns(), to_ns(m.header.stamp), m.label, int(m.kind),
                                               float(m.score), bool(m.early), int(m.elapsed_frames),
                                               int(m.segment_id)))

    def on_twist(m):
        v, w = m.twist.linear, m.twist.angular
        record.twists.append((time.time_ns(), to_ns(m.header.stamp), v.x, v.y, v.z, w.x, w.y, w.z))

    def on_tool(m):
        p, o = m.pose.position, m.pose.orientation
        record.tool.append((to_ns(m.header.stamp), p.x, p.y, p.z, o.x, o.y, o.z, o.w))

    def on_joints(m):
        stamp = to_ns(m.header.stamp)
        if not record.joints or stamp - record.joints[-1][0] >= VIDEO_PERIOD_NS:
            record.joints.append((stamp, *[float(q) for q in m.position]))

    def on_object(name, m):
        rows = record.objects.setdefault(name, [])
        stamp, p, o = to_ns(m.header.stamp), m.pose.position, m.pose.orientation
        if not rows or stamp - rows[-1][0] >= VIDEO_PERIOD_NS:
            rows.append((stamp, p.x, p.y, p.z, o.x, o.y, o.z, o.w))

    def on_task(m):
        record.task.append((time.time_ns(), m.mode, m.last_gesture, m.last_command, m.pending))

    last_frame = {"wall": 0.0}  # when the latest fused frame arrived: a replay is over once the graph caught up

    def on_hand_frame(m):
        record.hand_seq.append(int(m.seq))
        last_frame["wall"] = time.time()

    subscriptions = [
        (GroundTruth, "/ground_truth", on_truth, qos.RELIABLE),
        (GestureDecision, "/gesture/decision", on_decision, qos.RELIABLE),
        (TwistStamped, "/servo/twist_cmd", on_twist, qos.RELIABLE),
        (Bool, "/gripper/command", lambda m: record.gripper.append((time.time_ns(), bool(m.data))), qos.RELIABLE),
        (PoseStamped, "/tool_pose", on_tool, qos.SENSOR),
        (ServoStatus, "/servo/status", lambda m: record.status.append((time.time_ns(), int(m.code))), qos.RELIABLE),
        (TaskState, "/task/state", on_task, qos.LATCHED),
        (HandFrame, "/hand/frame", on_hand_frame, qos.SENSOR),
        (String, "/operator/events", lambda m: record.operator_events.append(json.loads(m.data)), qos.EVENT_LOG),
    ]
    if args.operator and not args.no_image:  # the run's pictures and video: iiwa_sim builds joint states only for them
        subscriptions += [(JointState, "/joint_states", on_joints, qos.SENSOR),
                          *((PoseStamped, f"/scene/{o.name}/pose", lambda m, name=o.name: on_object(name, m),
                             qos.SENSOR) for o in BREAKFAST.objects)]
    malformed = set()

    def on_malformed(topic, exc):
        if topic not in malformed:  # once per topic
            malformed.add(topic)
            print(f"[monitor] a message on {topic} does not deserialize (dropped; further ones silently): {exc}",
                  flush=True)

    for msg_type, topic, callback, profile in subscriptions:  # decoded by rosbags: the monitor takes every frame
        subscribe_checked(node, msg_type, topic, callback, profile, lambda exc, topic=topic: on_malformed(topic, exc))
    freeze_start_up_objects()  # no collector pause in the receive times it records
    expected = config.expected_endpoints(include_drivers=args.start_drivers)
    if args.recorder:
        expected += [(args.recorder, "sub", t) for s in inputs for t in s.publishes]
    start_pub = None
    if args.start_drivers:  # the drivers are up and armed: they start when the start time arrives
        from builtin_interfaces.msg import Time

        from gesture_hri.ros.replay_driver import START_TOPIC

        start_pub = node.create_publisher(Time, "/" + START_TOPIC, qos.LATCHED)
    mine = [t for _, t, _, _ in subscriptions if any(t in spec.publishes for spec in config.nodes)]

    def log(text):
        print(f"[monitor] {text}", flush=True)

    rc = 0
    try:
        deadline = time.monotonic() + args.ready_timeout
        next_report = time.monotonic() + 5.0
        while not stop["flag"]:
            missing = missing_endpoints(node, expected)
            missing += [f"monitor not matched with the publisher of {t}" for t in mine
                        if node.count_publishers(t) == 0]
            if start_pub is not None and start_pub.get_subscription_count() < len(inputs):
                missing.append(f"{start_pub.get_subscription_count()} of {len(inputs)} drivers subscribed to "
                               f"{start_pub.topic_name}")
            if not missing:
                break
            if time.monotonic() > deadline:
                log(f"graph not up after {args.ready_timeout:g} s; missing: " + "; ".join(missing))
                rc = 3
                break
            if time.monotonic() > next_report:
                log("waiting for: " + "; ".join(missing))
                next_report += 5.0
            executor.spin_once(timeout_sec=0.1)
        if rc == 0 and not stop["flag"]:
            start_at = 0.0 if args.live else time.time() + args.start_delay
            record.start_wall_ns = int(start_at * 1e9)
            if start_pub is not None:
                start_pub.publish(from_ns(record.start_wall_ns))
            write_text_atomic(run_dir / READY_FILE, json.dumps({"start_at": start_at, "duration_s": duration_s,
                                                                "rate": args.rate}))
            log(f"graph up ({len(expected)} endpoints matched)" +
                ("" if args.live else f"; replay starts at {start_at:.3f} ({duration_s:.1f} s of data at rate "
                                      f"{args.rate:g})"))
            end = None if args.live else start_at + (args.max_duration if args.operator else
                                                     duration_s / args.rate) + args.settle
            drivers = [] if args.live else [(s.name, "pub", t) for s in inputs for t in s.publishes]
            done_seen = False
            replay = not args.live and not args.operator
            while not stop["flag"] and (end is None or time.time() < end or (
                    replay and time.time() < min(last_frame["wall"] + args.settle, end + MAX_REPLAY_LAG_S))):
                # (a replay: until `settle` after the last fused frame too, which a loaded graph delivers late)
                executor.spin_once(timeout_sec=0.05)
                if args.operator and not done_seen and any(e["event"] == "task_done" for e in record.operator_events):
                    done_seen, end = True, min(end, time.time() + args.settle)
                if drivers and time.time() >= start_at and not args.operator:  # the operator starts when ready
                    late = missing_endpoints(node, drivers)
                    if late:
                        record.warnings.append("replay started before " + "; ".join(late) +
                                               ": the first frames may be lost (raise --start-delay)")
                        log(f"warning: {record.warnings[-1]}")
                    drivers = []
        if stop["flag"] and not args.live:  # TERM / Ctrl-C (for a live run: its normal end)
            started = record.start_wall_ns and time.time_ns() >= record.start_wall_ns
            record.interrupted = "during_replay" if started else "before_replay"
        failure = run_dir / FAILURE_FILE  # written by run_pipeline.sh before it stops the monitor
        # a node died: the robot halts on stale commands by itself; the record shows whether it did
        drain(executor, record, until_still_s=STILL_WAIT_S if failure.exists() else 0.0,
              robot_alive=lambda: node.count_publishers("/tool_pose") > 0)
        record.end_ns = time.time_ns()
        if record.operator_events:  # the operator's own start (later than start_at when it was slow to load)
            record.start_wall_ns = int(record.operator_events[0].get("start_ns", record.start_wall_ns))
        if failure.exists():
            record.failure = failure.read_text().strip()
        if rc == 0 and not args.no_image:
            save_scene(node, executor, run_dir / "final_scene.png", log)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if rc == 0 or record.decisions or record.tool:
        write_outputs(record, run_dir, plot=not args.no_plot)
        if record.operator_events and not args.no_image:
            from gesture_hri.pipeline.video import render_run

            started = time.monotonic()
            pictures = render_run(record, run_dir, video=not args.no_video, log=log)
            log(f"pictures ({time.monotonic() - started:.0f} s): " + ", ".join(str(p) for p in pictures.values()))
    return rc


MAX_REPLAY_LAG_S = 30.0  # a replay's recording waits at most this long past its planned end for late frames


STILL_WAIT_S = 5.0  # after a node died: how long the record waits for the robot to halt by itself


def drain(executor, record, limit_s: float = 2.0, until_still_s: float = 0.0, robot_alive=lambda: True) -> None:
    """Catch up with what is still queued when the run stops (a loaded machine lets the
    monitor fall behind): spin until a tool pose stamped after the stop has arrived; with
    ``until_still_s``, also until the robot is still (at most that long, and only while
    ``robot_alive()``: a dead simulator sends no more poses)."""
    from gesture_hri.pipeline.summary import still_at_end

    stop_ns = time.time_ns()
    deadline = time.monotonic() + limit_s
    while record.tool and record.tool[-1][0] < stop_ns and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    deadline = time.monotonic() + until_still_s
    while record.tool and not still_at_end(record) and time.monotonic() < deadline and robot_alive():
        executor.spin_once(timeout_sec=0.05)


def save_scene(node, executor, path: Path, log, timeout: float = 5.0) -> bool:
    """Ask iiwa_sim (/save_image) for a PNG of the scene."""
    from gesture_hri_msgs.srv import SaveImage

    client = node.create_client(SaveImage, "/save_image")
    if not client.wait_for_service(timeout_sec=timeout):
        log("no /save_image service: no final scene image")
        return False
    future = client.call_async(SaveImage.Request(path=str(path.resolve())))
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    result = future.result()
    if result is None or not result.success:
        log(f"final scene image failed: {result.message if result else 'no answer'}")
        return False
    log(f"final scene: {path}")
    return True


def write_outputs(record, run_dir: Path, plot: bool = True) -> dict:
    """record.json, summary.json, summary.txt (+ trajectory.png) in ``run_dir``; prints the summary."""
    from gesture_hri.pipeline.summary import format_summary, summarize

    record.save(run_dir / "record.json")
    summary = summarize(record)
    write_text_atomic(run_dir / "summary.json", json.dumps(summary, indent=2))
    text = format_summary(summary)
    write_text_atomic(run_dir / "summary.txt", text + "\n")
    if plot:
        from gesture_hri.pipeline.plots import plot_run

        plot_run(record, run_dir / "trajectory.png")
    print(text, flush=True)
    return summary
