"""`gesture-hri train`: train and save the deployable SG and DG models."""
import json

from gesture_hri.atomic_io import OutputInTheWay
from gesture_hri.cli.arg_types import positive_int
from gesture_hri.data.locate import DataNotFoundError
from gesture_hri.data.sources import REAL_MODELS_DIR, SYNTHETIC_MODELS_DIR, default_models_dir
from gesture_hri.errors import print_error
from gesture_hri.recognition.segmented_samples import DEFAULT_STREAMS
from gesture_hri.recognition.training import ONLINE_CHOICES, train_deployable


def register(subparsers):
    p = subparsers.add_parser("train", help="train the deployable gesture models (SG, online DG, full DG)")
    p.add_argument("--data", default=None, help="UC2017 data directory (default: data discovery)")
    p.add_argument("--out", default=None,
                   help=f"output models directory (default: {REAL_MODELS_DIR}, or {SYNTHETIC_MODELS_DIR} "
                        f"when the UC2017 static files are absent and SYNTHETIC data are used)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--online-model", choices=ONLINE_CHOICES, default="lstm",
                   help="online DG model family (default: lstm, the best on the benchmark)")
    p.add_argument("--exclude-subjects", type=int, nargs="+", default=[], metavar="ID",
                   help="leave these subjects out of training (e.g. to measure enrolment on unseen users)")
    p.add_argument("--no-segmented", action="store_true",
                   help="train on the clean samples only: no samples cut by the live segmentation from composed "
                        "streams of the training subjects, no non-gesture (NG) class")
    p.add_argument("--segmented-streams", type=positive_int, default=DEFAULT_STREAMS, metavar="N",
                   help=f"composed training streams to cut samples from (default {DEFAULT_STREAMS})")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args) -> int:
    try:
        out = args.out if args.out is not None else default_models_dir(args.data)
        summary = train_deployable(args.data, out, seed=args.seed, online=args.online_model,
                                   progress=not args.no_progress, exclude_subjects=args.exclude_subjects,
                                   segmented=not args.no_segmented, segmented_streams=args.segmented_streams)
    except (DataNotFoundError, OutputInTheWay) as exc:
        print_error(exc)
        return 2
    for role, info in summary.items():
        tag = " (SYNTHETIC data)" if info["synthetic"] else ""
        print(f"{role:<10} {info['model']:<26} train {info['train_s']:6.1f} s   "
              f"hold-out accuracy {100 * info['holdout_accuracy']:5.1f} %{tag}")
    print(f"models written to {out}")
    print(json.dumps({r: {k: v for k, v in i.items() if k != "params"} for r, i in summary.items()}))
    return 0
