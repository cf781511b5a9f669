"""Recognition benchmark: the paper's protocol (one run, seed 0) next to the paper's figures, plus timings.

Run: .venv/bin/python bench/recognition.py [--quick] [--out DIR]
Prints SG / DG tables (DG on SYNTHETIC data unless a DG10 file is found), SG LOSO,
the training time of the deployable models (2 torch threads) and the latency of one
online DG step and one SG classification on one CPU core, then our figures next to
the paper's and next to the targets of issue 3.
--quick skips the slowest paper baselines (Gaussian process, PV-TS KNN / SVM): a few
minutes instead of ~15.
"""
import argparse
import tempfile
import time

import numpy as np
import torch

from gesture_hri.data.locate import find_data_dir, static_file
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.uc2017 import load_static
from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.recognition.evaluation import COMPLETIONS
from gesture_hri.recognition.experiments import DEPLOYED_LABELS, run_protocol
from gesture_hri.recognition.training import train_deployable

PAPER_SG = {"ANN": (94.6, 87.9), "QDA": (94.9, 66.7), "RBF SVM": (95.2, 83.3), "Gaussian Process": (94.9, 69.7),
            "KNN": (93.9, 53.0), "Naive Bayes": (91.2, 69.7), "Random Forest": (95.6, 92.4)}
PAPER_DG_FULL = {"CI-FULL ANN": (99.3, 96.2), "CI-FULL LDA": (97.2, 92.5), "CI-FULL KNN": (96.5, 86.8),
                 "CI-FULL RF": (97.2, 86.8), "CI-FULL SVM": (97.9, 96.2), "PV-FULL ANN": (94.4, 66.0),
                 "PV-FULL LDA": (68.8, 50.9), "PV-FULL KNN": (84.7, 62.3), "PV-FULL RF": (88.9, 67.9),
                 "PV-FULL SVM": (79.2, 60.4)}
PAPER_DG_TS = {"PV-TS ANN": (77.8, 91.0, 88.9, 84.7), "PV-TS KNN": (70.8, 83.3, 81.2, 81.9),
               "PV-TS RF": (70.1, 88.9, 87.5, 80.6), "PV-TS SVM": (75.7, 89.6, 88.9, 81.2),
               "RAW-LSTM": (81.7, 95.1, 97.2, 96.5), "RAW-CNN": (84.7, 94.4, 92.4, 81.9)}


# issue 3: (description, target %, or target ms / s, "min" = at least / "max" = at most)
TARGETS = {
    "sg_trained": ("SG deployed, trained subjects (test)", 98.0, "min"),
    "sg_other": ("SG deployed, held-out subject", 95.0, "min"),
    "sg_loso": ("SG deployed, LOSO mean", 96.0, "min"),
    "dg_full": ("DG full gesture, deployed CI model (test)", 99.0, "min"),
    "dg_half": ("DG at 50 % completion, deployed online model (test)", 95.0, "min"),
    "dg_other": ("DG held-out subject, deployed CI model", 95.0, "min"),
    "train_s": ("training all deployable models, s (2 threads)", 60.0, "max"),
    "step_ms": ("one online DG step, ms (1 core)", 0.16, "max"),
    "sg_ms": ("one SG classification, ms (1 core)", 1.0, "max"),
}
DEPLOYED_ROWS = DEPLOYED_LABELS  # the rows the targets are read from


def _fmt(v):
    return " ".join(f"{100 * a:5.1f}" for a in v) if isinstance(v, list) else f"{100 * v:5.1f}"


def compare(results):
    print("\n== ours vs paper: test accuracy % (other subject) ==")
    for r in results["sg"]:
        paper = PAPER_SG.get(r["model"])
        ref = f"{paper[0]:5.1f} ({paper[1]:5.1f})" if paper else "   -"
        print(f"SG  {r['model']:<34} ours {_fmt(r['test'])} ({_fmt(r['other'])})   paper {ref}")
    syn = " [synthetic]" if results["dg_synthetic"] else ""
    for r in results["dg_full"]:
        paper = PAPER_DG_FULL.get(r["model"])
        ref = f"{paper[0]:5.1f} ({paper[1]:5.1f})" if paper else "   -"
        print(f"DG  {r['model']:<34} ours {_fmt(r['test'])} ({_fmt(r['other'])})   paper {ref}{syn}")
    for r in results["dg_online"]:
        paper = PAPER_DG_TS.get(r["model"])
        ref = " ".join(f"{a:5.1f}" for a in paper) if paper else "   -"
        print(f"DG  {r['model']:<34} ours@25/50/75/100 {_fmt(r['test'])} (other {_fmt(r['other'])})"
              f"   paper {ref}{syn}")
    if "sg_loso" in results:
        for name, per in results["sg_loso"].items():
            print(f"SG LOSO {name:<32} mean {100 * np.mean(list(per.values())):5.1f} %   (paper: not reported)")


def _per_call_ms(fn, repeats):
    fn()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats * 1e3


def timings(data_dir):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = train_deployable(data_dir, tmp, seed=0, progress=False, log=lambda m: print(f"  {m}"))
        total = time.perf_counter() - t0
        print(f"\n== deployable models: trained in {total:.1f} s in all (2 torch threads; target <= 60 s) ==")
        for role, info in summary.items():
            print(f"  {role:<10} {info['model']:<26} fit {info['train_s']:5.1f} s  "
                  f"hold-out {100 * info['holdout_accuracy']:5.1f} %{' (SYNTHETIC)' if info['synthetic'] else ''}")
        torch.set_num_threads(1)
        dep = load_deployed(tmp)
        static = load_static(static_file(data_dir))
        frame = static.frames[0]
        sg_ms = _per_call_ms(lambda: dep.classify_static(frame), 300)
        sample = generate_dynamic(n_subjects=1, reps_per_class=1, seed=3, static_set=static).samples[0]
        state = dep.dynamic_start()
        frames = iter(np.tile(sample, (50, 1)))
        step_ms = _per_call_ms(lambda: dep.dynamic_step(state, next(frames)), 2000)
        print(f"  one SG classification: {sg_ms:.3f} ms (target <= 1 ms), "
              f"one online DG step: {step_ms:.3f} ms (target <= 0.16 ms), 1 core")
    return {"train_s": total, "step_ms": step_ms, "sg_ms": sg_ms}


def _row(rows, name):
    return next((r for r in rows if r["model"] == name), None)


def target_report(results, timing):
    """Our figures next to the issue-3 targets (DG figures are on SYNTHETIC data unless a DG10 file was found)."""
    syn = " [synthetic]" if results["dg_synthetic"] else ""
    sg = _row(results["sg"], DEPLOYED_ROWS["sg"])
    full = _row(results["dg_full"], DEPLOYED_ROWS["dg_full"])
    online = _row(results["dg_online"], DEPLOYED_ROWS["dg_online"])
    ours = dict(timing)
    if sg:
        ours.update(sg_trained=100 * sg["test"], sg_other=100 * sg["other"])
    if "sg_loso" in results and DEPLOYED_ROWS["sg"] in results["sg_loso"]:
        ours["sg_loso"] = 100 * np.mean(list(results["sg_loso"][DEPLOYED_ROWS["sg"]].values()))
    if full:
        ours.update(dg_full=100 * full["test"], dg_other=100 * full["other"])
    if online:
        ours["dg_half"] = 100 * online["test"][COMPLETIONS.index(0.5)]
    print("\n== issue 3 targets ==")
    for key, (what, target, kind) in TARGETS.items():
        value = ours.get(key)
        if value is None:
            print(f"  {what:<55} ours    -   target {'>=' if kind == 'min' else '<='} {target}")
            continue
        met = value >= target if kind == "min" else value <= target
        tag = syn if key.startswith("dg") else ""
        print(f"  {what:<55} ours {value:7.3f}  target {'>=' if kind == 'min' else '<='} {target:<6} "
              f"{'met' if met else 'NOT met'}{tag}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=None)
    parser.add_argument("--out", default="runs/bench/recognition")
    parser.add_argument("--quick", action="store_true", help="skip the slowest paper baselines (GP, PV-TS KNN/SVM)")
    args = parser.parse_args()
    torch.set_num_threads(2)
    data_dir = find_data_dir(args.data)
    results = run_protocol(data_dir, args.out, seed=0, loso=True, skip_slow=args.quick)
    compare(results)
    target_report(results, timings(data_dir))


if __name__ == "__main__":
    main()
