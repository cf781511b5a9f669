"""`gesture-hri calibrate`: fit the segmentation thresholds on composed streams (genetic algorithm)."""
import time

from gesture_hri.online.calibration import calibrate_segmentation
from gesture_hri.online.offline import fuse_stream, scenario_variant
from gesture_hri.online.params_file import write_node_parameters
from gesture_hri.online.segmentation import SegmentationParams
from gesture_hri.stream.compose import compose


def register(subparsers):
    p = subparsers.add_parser("calibrate", help="fit the segmentation thresholds on composed streams (writes params/)")
    p.add_argument("--scenario", nargs="+", default=["default"],
                   help="scenario names/files to compose (default: default)")
    p.add_argument("--seeds", nargs="+", type=int, default=[10, 11],
                   help="one stream per scenario and seed (default: 10 11)")
    p.add_argument("--subjects", nargs="+", type=int, default=None,
                   help="static-data subjects of the calibration streams (default: the scenario's)")
    p.add_argument("--data", default=None, help="UC2017 data directory (default: data discovery)")
    p.add_argument("--window", type=int, default=SegmentationParams().window, help="motion window (odd frames)")
    p.add_argument("--maxiter", type=int, default=60, help="generations of the evolutionary search")
    p.add_argument("--popsize", type=int, default=12, help="population size factor (x number of parameters)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search")
    p.add_argument("--out", default="params/segmentation.yaml", help="parameter file to write")
    p.set_defaults(func=run)


def run(args) -> int:
    streams, names = [], []
    for scenario in args.scenario:
        for seed in args.seeds:
            overrides = {"seed": seed}
            if args.subjects:
                overrides.update(subjects=list(args.subjects), dg_subjects=None)
            stream = compose(scenario_variant(scenario, **overrides), args.data)
            streams.append((fuse_stream(stream).frames, stream.truth.phase))
            names.append(f"{stream.name} (seed {seed}, {stream.duration_s:.0f} s)")
    print(f"calibrating on {len(streams)} streams: {', '.join(names)}")
    t0 = time.perf_counter()
    generation = [0]

    def progress(accuracy):
        generation[0] += 1
        if generation[0] % 10 == 0:
            print(f"  generation {generation[0]}: best frame accuracy {100 * accuracy:.2f} %")

    params, score = calibrate_segmentation(streams, SegmentationParams(window=args.window), seed=args.seed,
                                           maxiter=args.maxiter, popsize=args.popsize, progress=progress)
    print(f"done in {time.perf_counter() - t0:.1f} s: frame accuracy {100 * score.accuracy:.2f} % "
          f"(over-segmentation {100 * score.over_segmentation:.2f} %, "
          f"under-segmentation {100 * score.under_segmentation:.2f} %, "
          f"{score.detected_blocks} blocks for {score.true_blocks} true moving runs)")
    header = (f"Segmentation node (gesture-hri run segmentation --ros-args --params-file {args.out}).\n"
              f"Written by `gesture-hri calibrate` (differential evolution, seed {args.seed}) on: {', '.join(names)}.\n"
              f"Frame accuracy on these streams {100 * score.accuracy:.2f} %, over-segmentation "
              f"{100 * score.over_segmentation:.2f} %, under-segmentation {100 * score.under_segmentation:.2f} %.\n"
              "Units: cm/s, cm/s^2, raw/s, raw/s^2 per frame at frame_rate_hz; lengths in frames. See docs/online.md.")
    write_node_parameters(args.out, "segmentation", params.as_dict(), header)
    for name, value in params.as_dict().items():
        print(f"  {name:<22} {value:g}")
    print(f"written to {args.out}")
    return 0

