"""`gesture-hri calibrate`: fit the segmentation thresholds (genetic algorithm) or, with ``--decision``,
the decision thresholds (grid search on recorded classifier outputs) on composed streams."""
import time
from pathlib import Path

from gesture_hri.cli.arg_types import positive_int
from gesture_hri.online.calibration import calibrate_segmentation
from gesture_hri.online.offline import fuse_stream, load_variant
from gesture_hri.online.params_file import check_parameters_out, write_node_parameters
from gesture_hri.online.segmentation import SegmentationParams
from gesture_hri.stream.compose import compose


def register(subparsers):
    p = subparsers.add_parser("calibrate", help="fit the segmentation (or, --decision, the decision) thresholds on "
                                               "composed streams (writes params/)")
    p.add_argument("--scenario", nargs="+", default=["default"],
                   help="scenario names/files to compose (default: default)")
    p.add_argument("--seeds", nargs="+", type=int, default=[10, 11],
                   help="one stream per scenario and seed (default: 10 11)")
    p.add_argument("--subjects", nargs="+", type=int, default=None,
                   help="static-data subjects of the calibration streams (default: the scenario's)")
    p.add_argument("--data", default=None, help="UC2017 data directory (default: data discovery)")
    p.add_argument("--window", type=int, default=SegmentationParams().window, help="motion window (odd frames)")
    p.add_argument("--maxiter", type=positive_int, default=60, help="generations of the evolutionary search")
    p.add_argument("--popsize", type=positive_int, default=12,
                   help="population size factor (x number of parameters)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search")
    p.add_argument("--out", default=None,
                   help="parameter file to write (default: params/segmentation.yaml, or params/decision.yaml)")
    d = p.add_argument_group("decision thresholds (--decision)")
    d.add_argument("--decision", action="store_true",
                   help="fit tau_static, new_pose_change, tau_dynamic, tau_early, early_frames, min_early_frames, "
                        "pause_commit, tau_pause, non_gesture_weight instead")
    d.add_argument("--models", default="models", help="deployed models (gesture-hri train); the static model is "
                                                      "refitted per stream without that stream's subjects")
    d.add_argument("--dg-subjects", nargs="+", type=int, default=[101, 102, 103, 104],
                   help="dynamic-data subjects of the streams, unseen by the DG models (default: 101-104 of the "
                        "scenario's synthetic set, whose DG models are trained on another seed)")
    d.add_argument("--segmentation", default="params/segmentation.yaml", help="segmentation parameters to use")
    d.add_argument("--online-weight", type=float, default=None,
                   help="weight of the online model in a block's final scores, as the dg_classifier's "
                        "final_online_weight (default: params/dg_classifier.yaml's, else the node's default)")
    d.add_argument("--min-early-precision", type=float, default=0.95,
                   help="fraction of early commits that must be correct (default 0.95)")
    p.set_defaults(func=run)


def scenario_inputs(args) -> list[Path]:
    """The scenario files among ``--scenario`` (the others are names of shipped scenarios)."""
    return [Path(s) for s in args.scenario if Path(s).is_file()]


def run(args) -> int:
    if args.decision:
        return run_decision(args)
    args.out = args.out or "params/segmentation.yaml"
    check_parameters_out(args.out, "segmentation", scenario_inputs(args))
    start = SegmentationParams(window=args.window)  # a bad window refused before the streams are composed
    streams, names = [], []
    for scenario in args.scenario:
        for seed in args.seeds:
            overrides = {"seed": seed}
            if args.subjects:
                overrides.update(subjects=list(args.subjects), dg_subjects=None)
            stream = compose(load_variant(scenario, **overrides), args.data)
            streams.append((fuse_stream(stream).frames, stream.truth.phase))
            names.append(f"{stream.name} (seed {seed}, {stream.duration_s:.0f} s)")
    print(f"calibrating on {len(streams)} streams: {', '.join(names)}")
    t0 = time.perf_counter()
    generation = [0]

    def progress(accuracy):
        generation[0] += 1
        if generation[0] % 10 == 0:
            print(f"  generation {generation[0]}: best frame accuracy {100 * accuracy:.2f} %")

    params, score = calibrate_segmentation(streams, start, seed=args.seed,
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


def run_decision(args) -> int:
    """Fit the decision thresholds on cross-fitted classifier outputs; write params/decision.yaml."""
    from gesture_hri.data.locate import find_data_dir, static_file
    from gesture_hri.data.uc2017 import load_static
    from gesture_hri.online.decision_calibration import cross_fitted_static, fit_decision_params, record_scores
    from gesture_hri.online.dynamic_block import shipped_block_settings
    from gesture_hri.online.params_file import read_node_parameters
    from gesture_hri.recognition.deployed import load_deployed
    from gesture_hri.recognition.training import make_deployable

    out = args.out or "params/decision.yaml"
    check_parameters_out(out, "decision", [*scenario_inputs(args), args.segmentation])
    if not 0.0 < args.min_early_precision <= 1.0:
        raise SystemExit(f"calibrate --decision: --min-early-precision must be in (0, 1], got "
                         f"{args.min_early_precision}")
    subjects = list(args.subjects or [1, 2, 3, 4, 5])
    if len(subjects) < 3 or len(args.dg_subjects) < 2:
        raise SystemExit("calibrate --decision: needs at least 3 --subjects and 2 --dg-subjects")
    seg = SegmentationParams.from_dict(read_node_parameters(args.segmentation, "segmentation"), args.segmentation)
    block = shipped_block_settings()
    if args.online_weight is not None:
        block["online_weight"] = args.online_weight
    online_weight = block["online_weight"]
    if not 0.0 <= online_weight <= 1.0:
        raise SystemExit(f"calibrate --decision: --online-weight must be in [0, 1], got {online_weight}")
    models = load_deployed(args.models)
    static_set = load_static(static_file(args.data or find_data_dir()))
    records, names = [], []
    t0 = time.perf_counter()
    for i, (scenario, seed) in enumerate((sc, sd) for sc in args.scenario for sd in args.seeds):
        pair = [subjects[i % len(subjects)], subjects[(i + 1) % len(subjects)]]
        dg_pair = [args.dg_subjects[i % len(args.dg_subjects)], args.dg_subjects[(i + 1) % len(args.dg_subjects)]]
        stream = compose(load_variant(scenario, seed=seed, subjects=pair, dg_subjects=dg_pair), args.data)
        fold = cross_fitted_static(models, static_set, subjects, pair, lambda: make_deployable("sg"))
        records.append(record_scores(fold, seg, stream, fuse_stream(stream), **block))
        names.append(f"{stream.name} (seed {seed}, subjects {pair}, DG subjects {dg_pair}, {stream.duration_s:.0f} s)")
        print(f"  recorded {names[-1]}")
    fit = fit_decision_params(records, min_early_precision=args.min_early_precision)
    early = (f"{fit.early_commits} early commits, {100 * fit.early_precision:.0f} % correct" if fit.early_commits
             else "no early commits")
    print(f"done in {time.perf_counter() - t0:.1f} s ({fit.candidates} candidates): event F1 {fit.f1:.3f} "
          f"(precision {fit.precision:.3f}, recall {fit.recall:.3f}), {early}")
    header = (f"Decision node (gesture-hri run decision --ros-args --params-file {out}).\n"
              "All of these can be changed while the node runs: gesture-hri param set decision tau_static 0.9\n"
              "Rule (docs/online.md): SG_t if p >= tau_static and motion static; DG_t if the full-gesture\n"
              "p >= tau_dynamic at the block's end; early commit of a dynamic gesture when the same class\n"
              "keeps an online score >= tau_early for early_frames consecutive frames, at least\n"
              "min_early_frames into the block; at a pause of the block's motion, DG_t if the block's final p as\n"
              "it would end there >= tau_pause (pause_commit; if the block runs on, its final may name a second\n"
              "gesture); the non-gesture class NG is never accepted (its full-gesture score weighted by\n"
              "non_gesture_weight first), nor a block shorter than min_final_frames (a return; not fitted).\n"
              "At most one decision per segment otherwise;\n"
              "the static sample right after a classified dynamic block, accepted or rejected (perhaps only its\n"
              "end pose), only after end_pose_dwell_s still - after a rejected\n"
              "block at once if the hand changed shape by new_pose_change (raw glove units) as it came to rest;\n"
              "after an accepted one only if it is such a new pose (the gesture's end pose is never a command).\n"
              f"Written by `gesture-hri calibrate --decision` (grid search, early commits >= "
              f"{100 * args.min_early_precision:.0f} % correct) for the models of {args.models} (DG final scores with "
              f"final_online_weight {online_weight:g}, full_lead_crops {list(block['lead_crops'])}, full_motion_crop "
              f"{str(block['motion_crop']).lower()}), static model\n"
              f"refitted without each stream's subjects, on: {'; '.join(names)}.\n"
              f"Event F1 on these streams {fit.f1:.3f} (precision {fit.precision:.3f}, recall {fit.recall:.3f}), "
              f"{early}.\nRe-run after retraining the models: the scores' scale depends on the model.")
    write_node_parameters(out, "decision", fit.params.as_dict(), header)
    for name, value in fit.params.as_dict().items():
        print(f"  {name:<18} {value}")
    print(f"written to {out}")
    return 0
