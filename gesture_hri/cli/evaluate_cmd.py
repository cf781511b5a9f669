"""`gesture-hri evaluate`: the paper's evaluation protocol, or scoring of trained models on a file.

Without --models: paper-protocol tables (SG and DG), LOSO and PNG plots.
With --models MODELS --data FILE.h5: score the trained models on any UC2017-format
file (static or dynamic layout, auto-detected); --json prints machine-readable results.
"""
import json
import sys
from pathlib import Path

import torch

from gesture_hri.data.uc2017 import UC2017Error, file_kind, load_dynamic, load_static
from gesture_hri.errors import print_error
from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.recognition.evaluation import score_report
from gesture_hri.recognition.persistence import ModelFormatError


def register(subparsers):
    p = subparsers.add_parser("evaluate", help="evaluate gesture models (paper protocol, or trained models on a file)")
    p.add_argument("--data", default=None, help="data directory (protocol) or UC2017 .h5 file (with --models)")
    p.add_argument("--models", default=None, help="trained models directory (from `gesture-hri train`)")
    p.add_argument("--json", action="store_true", help="print JSON results (with --models)")
    p.add_argument("--out", default="runs/evaluation",
                   help="directory for the plots (protocol mode; default runs/evaluation)")
    p.add_argument("--quick", action="store_true", help="protocol mode: fewer models")
    p.add_argument("--no-loso", action="store_true", help="protocol mode: skip leave-one-subject-out")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)


def score_models(models_dir, data_file) -> dict:
    """Score the models of ``models_dir`` that fit the layout of ``data_file``."""
    data_file = Path(data_file)
    kind = file_kind(data_file)
    data = load_static(data_file) if kind == "static" else load_dynamic(data_file)
    roles = ("sg",) if kind == "static" else ("dg_online", "dg_full")
    result = {"file": str(data_file), "layout": kind, "synthetic": bool(getattr(data, "synthetic", False)),
              "models": {}}
    deployed = load_deployed(models_dir, roles)  # the models deployed.json names, checked as the nodes check them
    for role in roles:
        model, meta = getattr(deployed, role), deployed.metadata[role]
        result["models"][role] = {"model": meta["model_class"],
                                  **score_report(model, data, meta.get("class_names", data.class_names))}
    return result


def _print_scores(result):
    tag = " (SYNTHETIC)" if result["synthetic"] else ""
    print(f"{result['file']}: {result['layout']} layout{tag}")
    for role, rep in result["models"].items():
        print(f"  {role}: accuracy {100 * rep['accuracy']:.1f} % on {rep['n_samples']} samples")
        print("    per subject: " + ", ".join(f"{s}: {100 * a:.1f}" for s, a in rep["per_subject"].items()))
        if "accuracy_at_completion" in rep:
            print("    at completion: " + ", ".join(f"{float(q):.0%}: {100 * a:.1f}"
                                                    for q, a in rep["accuracy_at_completion"].items()))


def run(args) -> int:
    torch.set_num_threads(2)
    if args.models is not None:
        if args.data is None or not Path(args.data).is_file():
            print(f"error: --models needs --data FILE.h5 (got {args.data})", file=sys.stderr)
            return 2
        try:
            result = score_models(args.models, args.data)
        except (UC2017Error, ModelFormatError, OSError) as exc:
            print_error(exc)
            return 1
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            _print_scores(result)
        return 0
    from gesture_hri.recognition.experiments import run_protocol
    run_protocol(args.data, args.out, seed=args.seed, quick=args.quick, loso=not args.no_loso)
    return 0
