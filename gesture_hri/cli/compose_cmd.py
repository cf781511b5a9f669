"""`gesture-hri compose`: compose a scenario into a rosbag2 MCAP bag of glove, tracker and ground-truth streams."""
from gesture_hri.errors import print_error


def register(subparsers):
    parser = subparsers.add_parser("compose", help="compose a scenario into a sensor-stream bag")
    parser.add_argument("--scenario", default="default",
                        help="scenario YAML file, or a name in params/scenarios/ (default: default)")
    parser.add_argument("--data", default=None, help="UC2017 data directory (default: discovered)")
    parser.add_argument("--out", help="bag directory to create (omit to only print the summary)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing bag written by gesture_hri (anything else is refused); the new "
                             "bag is written to a temporary sibling and renamed into place when complete")
    parser.add_argument("--events", action="store_true", help="also list the gesture events")
    parser.set_defaults(func=compose_cmd)


def compose_cmd(args) -> int:
    from gesture_hri.data.locate import DataNotFoundError
    from gesture_hri.stream.bag import BagError, check_bag_replaceable
    from gesture_hri.stream.compose import compose
    from gesture_hri.stream.scenario import ScenarioError, load_scenario
    from gesture_hri.stream.stream_bag import write_stream_bag

    if args.out:
        try:
            check_bag_replaceable(args.out, args.overwrite)  # before composing, not after
        except BagError as exc:
            print_error(exc)
            return 1
    try:
        scenario = load_scenario(args.scenario)
        print(scenario.describe())
        stream = compose(scenario, args.data)
    except (ScenarioError, DataNotFoundError) as exc:
        print_error(exc)
        return 2
    print(stream.summary())
    if args.events:
        for e in stream.events:
            start, end = (e.start_stamp - stream.start_ns) / 1e9, (e.end_stamp - stream.start_ns) / 1e9
            print(f"  #{e.index:3d} {e.label:5s} {e.kind:7s} {start:8.3f}-{end:8.3f} s  subject {e.subject}")
    if args.out:
        try:
            counts = write_stream_bag(stream, args.out, overwrite=args.overwrite)
        except BagError as exc:
            print_error(exc)
            return 1
        print(f"wrote {args.out}: " + ", ".join(f"{t} {n}" for t, n in counts.items()))
    return 0
