"""`gesture-hri enroll`: adapt the deployable models to one user (labelled samples, a recorded or a live guided session)."""
import json
import os
import sys
import time
from pathlib import Path

from gesture_hri.atomic_io import write_text_atomic
from gesture_hri.cli.arg_types import positive_float
from gesture_hri.errors import print_error
from gesture_hri.online.params_file import shipped_params_file
from gesture_hri.stream.topics import GLOVE_TOPIC, TRACKER_TOPIC

SENSOR_TOPICS = (GLOVE_TOPIC, TRACKER_TOPIC)


def register(subparsers):
    p = subparsers.add_parser("enroll", help="adapt the deployable models to one user (writes a models directory)")
    p.add_argument("--models", required=True, help="base models directory (gesture-hri train)")
    p.add_argument("--out", required=True, help="enrolled models directory to create")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", help="the user's labelled samples: an SG24 and/or DG10 file (UC2017 layout) or a "
                                    "directory holding them")
    src.add_argument("--bag", help="a recorded guided session (needs --prompts)")
    src.add_argument("--live", action="store_true", help="run the guided session now, recording the sensors")
    p.add_argument("--prompts", help="prompt schedule of the session: a scenario file or name (e.g. enrollment)")
    p.add_argument("--record", help="--live: bag to record the session to (default: OUT-session)")
    p.add_argument("--segmentation", default=None,
                   help="segmentation parameter file (default: the shipped params/segmentation.yaml)")
    p.add_argument("--sensor-timeout", type=positive_float, default=30.0,
                   help="--live: s to wait for the sensor topics")
    p.add_argument("--allow-missing-classes", action="store_true",
                   help="adapt even when some classes of a kind have no sample (default: refuse)")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it is an enrolled models directory")
    p.set_defaults(func=run)


def run(args) -> int:
    # before torch loads: OpenMP threads that spin while waiting slow training 10x on a busy 2-core machine
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from gesture_hri.online.enrollment_session import SessionError
    from gesture_hri.recognition.enrollment import EnrollmentError, EnrollmentParams, check_out_dir

    report = None
    try:
        if (args.bag or args.live) and not args.prompts:
            raise EnrollmentError("--bag and --live need --prompts SCENARIO (the prompt schedule)")
        check_out_dir(Path(args.out), Path(args.models), args.overwrite)  # before a session is recorded or cut
        params = EnrollmentParams(min_per_class=0) if args.allow_missing_classes else EnrollmentParams()
        if args.data:
            from gesture_hri.recognition.enrollment import load_user_data

            user = load_user_data(args.data)
        else:
            bag = args.bag or record_session(args)
            segmentation = args.segmentation or shipped_params_file("segmentation.yaml")
            user, report = session_user(bag, args.prompts, segmentation)
        return finish(args, user, params, report)
    except SessionError as exc:
        write_failure_report(args.out, exc.report)
        return fail(exc)
    except (EnrollmentError, ValueError, OSError, RuntimeError) as exc:
        if report is not None:
            write_failure_report(args.out, report)
        return fail(exc)


def fail(exc) -> int:
    """One line (the traceback first with `gesture-hri --debug` / GESTURE_HRI_DEBUG=1); exit status 2."""
    print_error(exc)
    return 2


def finish(args, user, params, report) -> int:
    from gesture_hri.recognition.enrollment import ENROLLMENT_FILE, enroll

    record = enroll(args.models, user, args.out, params, overwrite=args.overwrite, report=report,
                    log=lambda m: print(m, file=sys.stderr))
    for role, acc in record["holdout_accuracy_training_subjects"].items():
        print(f"{role:<10} adapted; training subjects' hold-out {100 * acc['base']:5.1f} % -> "
              f"{100 * acc['enrolled']:5.1f} %")
    for role in record["kept"]:
        print(f"{role:<10} kept (no user samples of its kind)")
    print(f"adaptation {record['compute_s']:.1f} s (CPU {record['compute_cpu_s']:.1f} s; re-deriving the training data "
          f"{record['rederive_s']:.1f} s)")
    print(f"enrolled models written to {args.out} ({ENROLLMENT_FILE}"
          + (", enrollment_report.json)" if report is not None else ")"))
    return 0


def session_user(bag, prompts, segmentation):
    """The user's samples of a recorded guided session, and its quality report (printed)."""
    from gesture_hri.online.enrollment_session import ANCHOR_KEY, session_samples, summary_lines
    from gesture_hri.online.offline import fuse_stream
    from gesture_hri.online.params_file import read_node_parameters
    from gesture_hri.online.segmentation import SegmentationParams
    from gesture_hri.recognition.enrollment import UserSamples
    from gesture_hri.stream.bag import bag_info
    from gesture_hri.stream.scenario import load_scenario
    from gesture_hri.online.dynamic_block import shipped_block_settings, training_excursion_cm
    from gesture_hri.stream.stream_bag import read_stream_bag

    scenario = load_scenario(prompts)
    seg = SegmentationParams.from_dict(read_node_parameters(segmentation, "segmentation"), segmentation)
    info = bag_info(bag)
    stream = read_stream_bag(bag)
    if len(stream.glove_stamps) < 2:
        raise ValueError(f"{bag}: no glove frames")
    anchor = info["custom_data"].get(ANCHOR_KEY)
    anchor = int(anchor) if anchor is not None else stream.start_ns
    fused = fuse_stream(stream)
    recording_s = (max(int(stream.glove_stamps[-1]), int(stream.tracker_stamps[-1])) - anchor) / 1e9
    # non-gesture samples move as far as the segmented training blocks must (from where the node scores blocks)
    excursion = training_excursion_cm(shipped_block_settings()["min_excursion_cm"])
    static, dynamic, report = session_samples(fused.stamps_ns, fused.frames, scenario, seg, anchor, recording_s,
                                              excursion)
    report["bag"] = str(bag)
    for line in summary_lines(report):
        print(line, file=sys.stderr)
    return UserSamples(static, dynamic, f"{bag} (prompts {scenario.source})"), report


def write_failure_report(out, report) -> None:
    """The quality report of a session that was refused, beside ``OUT`` (atomically; a file of that name that is
    no such report is left alone); a report that cannot be written costs one line, not the session's error."""
    path = Path(f"{out}-enrollment_report.json")
    try:
        if path.exists() or path.is_symlink():
            try:
                previous = json.loads(path.read_text())
            except (OSError, ValueError):
                previous = None
            if not (isinstance(previous, dict) and "prompts" in previous and "matched" in previous):
                print(f"quality report not written: {path} exists and is no enrolment report", file=sys.stderr)
                return
        write_text_atomic(path, json.dumps(report, indent=2) + "\n")
    except OSError as exc:
        print(f"quality report not written: {exc}", file=sys.stderr)
        return
    print(f"quality report written to {path}", file=sys.stderr)


class PromptDisplay:
    """Terminal prompts: the current gesture with its countdown, the next one, and the progress."""

    def __init__(self, prompts, total_s: float, stream=sys.stdout):
        self.prompts, self.total_s, self.stream = prompts, total_s, stream
        self.tty = stream.isatty()
        self.shown = None

    def update(self, t: float) -> None:
        current = next((p for p in self.prompts if p.start_s - p.lead_s <= t < p.end_s), None)
        upcoming = next((p for p in self.prompts if p.start_s - p.lead_s > t), None)
        if current is None:
            text = (f"get ready: {upcoming.label} in {upcoming.start_s - t:3.1f} s" if upcoming
                    else "done, hold still")
        else:
            what = "hold" if current.kind == "static" else "perform, then rest"
            nxt = f" | next {upcoming.label}" if upcoming else ""
            text = (f"[{current.index + 1:2d}/{len(self.prompts)}] {current.label:<5} {what} "
                    f"{max(0.0, current.end_s - t):3.1f} s{nxt}")
        done = int(30 * min(1.0, t / self.total_s))
        line = f"{'#' * done}{'.' * (30 - done)} {t:5.1f}/{self.total_s:.0f} s  {text}"
        key = (current.index if current else None, upcoming.index if upcoming else None)
        if self.tty:
            self.stream.write("\r" + line.ljust(100))
            self.stream.flush()
        elif key != self.shown:
            print(line, file=self.stream, flush=True)
        self.shown = key


def record_session(args) -> str:
    """Run the guided session: prompts on the terminal, the sensor topics recorded to a bag; returns the bag path."""
    import rclpy
    from rclpy.serialization import deserialize_message

    from gesture_hri.online.enrollment_session import ANCHOR_KEY, MATCH_TOLERANCE_S, SCENARIO_KEY, prompt_schedule
    from gesture_hri.recognition.enrollment import EnrollmentError
    from gesture_hri.ros.introspection import message_class, subscription_qos
    from gesture_hri.ros.time import to_ns
    from gesture_hri.ros.tool_node import tool_node, wait_for_topics
    from gesture_hri.stream.bag import BagWriter
    from gesture_hri.stream.scenario import load_scenario

    scenario = load_scenario(args.prompts)
    prompts, total_s = prompt_schedule(scenario)
    bag_path = args.record or f"{args.out}-session"
    print(f"guided enrolment: {len(prompts)} prompts, {total_s:.0f} s; recording {', '.join(SENSOR_TOPICS)} "
          f"to {bag_path}", file=sys.stderr)
    with tool_node("gesture_hri_enroll") as node:
        found = wait_for_topics(node, SENSOR_TOPICS, timeout=args.sensor_timeout)
        missing = [t for t in SENSOR_TOPICS if t not in found]
        if missing:
            raise EnrollmentError(f"no publisher of {', '.join(missing)} within {args.sensor_timeout:g} s "
                                  f"(are the drivers running?)")
        with BagWriter(bag_path) as bag:
            first = {}  # wall time and header stamp of the first glove message: the session clock's zero

            def recorder(topic, msgtype):
                cls = message_class(msgtype)

                def on_raw(data):
                    bag.write(topic, time.time_ns(), data)
                    if topic == GLOVE_TOPIC and not first:
                        first.update(wall=time.time_ns(), stamp=to_ns(deserialize_message(data, cls).header.stamp))
                return node.create_subscription(cls, topic, on_raw, subscription_qos(node, topic), raw=True)

            for topic, msgtype in found.items():
                bag.add_topic(topic, msgtype)
            subscriptions = [recorder(t, m) for t, m in found.items()]
            deadline = time.monotonic() + args.sensor_timeout
            while not first and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            if not first:
                raise EnrollmentError(f"no glove frame within {args.sensor_timeout:g} s")
            display = PromptDisplay(prompts, total_s)
            while (t := (time.time_ns() - first["wall"]) / 1e9) < total_s + MATCH_TOLERANCE_S:  # late gestures too
                display.update(t)
                rclpy.spin_once(node, timeout_sec=0.02)
            print(file=sys.stdout)
            bag.set_custom_data(ANCHOR_KEY, str(first["stamp"]))
            bag.set_custom_data(SCENARIO_KEY, str(scenario.source))
            del subscriptions
    print(f"session recorded to {bag_path} (to enrol from it again: --bag {bag_path} --prompts {args.prompts})",
          file=sys.stderr)
    return bag_path
