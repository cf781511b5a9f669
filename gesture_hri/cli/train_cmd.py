"""`gesture-hri train`: train and save the deployable SG and DG models."""
import json

from gesture_hri.recognition.training import ONLINE_CHOICES, train_deployable


def register(subparsers):
    p = subparsers.add_parser("train", help="train the deployable gesture models (SG, online DG, full DG)")
    p.add_argument("--data", default=None, help="UC2017 data directory (default: data discovery)")
    p.add_argument("--out", default="models", help="output models directory (default: models)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--online-model", choices=ONLINE_CHOICES, default="lstm",
                   help="online DG model family (default: lstm, the best on the benchmark)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args) -> int:
    summary = train_deployable(args.data, args.out, seed=args.seed, online=args.online_model,
                               progress=not args.no_progress)
    for role, info in summary.items():
        tag = " (SYNTHETIC data)" if info["synthetic"] else ""
        print(f"{role:<10} {info['model']:<26} train {info['train_s']:6.1f} s   "
              f"hold-out accuracy {100 * info['holdout_accuracy']:5.1f} %{tag}")
    print(f"models written to {args.out}")
    print(json.dumps({r: {k: v for k, v in i.items() if k != "params"} for r, i in summary.items()}))
    return 0
