"""Enrolment benchmark (issue 9): unseen users before and after `gesture-hri enroll` from 1 and 2 samples per class.

Each user is a UC2017 subject left out of training (`train_deployable(exclude_subjects=[u])`,
as `gesture-hri train --exclude-subjects u`) paired with an unseen SYNTHETIC DG performer
(synthetic subjects after the training ones; same generator seed). Per user and samples
per class k (drawn seeded; the k=1 samples are among the k=2 ones), the enrolment runs
through `enroll` on the base models and is measured on the user's *other* samples
(the same for every k): SG accuracy, DG full-gesture accuracy, online DG accuracy at 50 %
and 100 % of the gesture; plus the accuracy on the training subjects' hold-out before and
after, and the adaptation compute time. Variants compared (EnrollmentParams):

- ``method``: the default (per-subject glove standardisation + weighted extra trees;
  DG user samples x5, LSTM fine-tuned 2 epochs);
- ``retrain only``: the same without the glove standardisation, user samples once (DG x1).

Usage: .venv/bin/python bench/enrollment.py [--data DIR] [--users 5 6 7] [--json FILE]
"""
import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch loads (see gesture_hri/cli/enroll_cmd.py)

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from gesture_hri.atomic_io import write_text_atomic  # noqa: E402
from gesture_hri.data.synthetic import generate_dynamic  # noqa: E402
from gesture_hri.recognition.deployed import load_deployed  # noqa: E402
from gesture_hri.recognition.enrollment import EnrollmentParams, UserSamples, enroll  # noqa: E402
from gesture_hri.recognition.evaluation import online_probas  # noqa: E402
from gesture_hri.recognition.training import train_deployable, training_sets  # noqa: E402

VARIANTS = {"method": EnrollmentParams(),
            "retrain only": EnrollmentParams(sg_calibration=False, sg_copies=1, dg_copies=1)}
TARGETS = {"SG after enrolment (2 per class)": ">= 98 %", "training subjects' drop": "<= 1 point",
           "adaptation compute": "<= 30 s on 2 cores"}


def picks(labels, classes, per_class, rng):
    """Indices of ``per_class`` samples of each class (the first of a fixed random order)."""
    order = rng.permutation(len(labels))
    return np.concatenate([order[labels[order] == c][:per_class] for c in classes])


def unseen_users(data_dir, seed: int, users, dg_offset: int = 0):
    """(static set of every subject, SYNTHETIC DG set with unseen performers, [(user, DG performer)]).

    Each UC2017 user is paired with a synthetic DG performer after the training ones
    (same generator seed as the training set, so the training performers are the same),
    skipping the first ``dg_offset`` of them (another set of unseen performers, to choose
    options on without choosing them on the benchmark's own).
    """
    sources, _ = training_sets(data_dir, seed, log=lambda *_: None)
    static_all, dynamic_train = sources["sg"], sources["dg_online"]
    trained = set(np.unique(dynamic_train.subjects))
    unseen_dg = generate_dynamic(n_subjects=len(trained) + dg_offset + len(users), seed=seed, static_set=static_all)
    dg_ids = sorted(set(np.unique(unseen_dg.subjects)) - trained)[dg_offset:]
    return static_all, unseen_dg, [(int(u), int(d)) for u, d in zip(users, dg_ids)]


def enrolment_picks(static, dynamic, per_class, seed: int, user: int, dg_user: int):
    """({k: indices}, {k: indices}): the user's enrolment samples, static and dynamic, for each k per class.

    Seeded per user; the k=1 samples are among the k=2 ones.
    """
    order_s = {k: picks(static.labels, range(1, 25), k, np.random.default_rng([seed, user])) for k in per_class}
    order_d = {k: picks(dynamic.labels, range(1, 11), k, np.random.default_rng([seed, dg_user])) for k in per_class}
    return order_s, order_d


def measure(models, static, dynamic) -> dict:
    sg = float(np.mean(models.sg.predict(static.frames) == static.labels))
    full = float(np.mean(models.dg_full.predict(dynamic.samples) == dynamic.labels))
    half, whole = online_probas(models.dg_online, dynamic.samples, (0.5, 1.0))
    classes = models.dg_online.classes_
    return {"sg": sg, "dg_full": full, "dg_online_50": float(np.mean(classes[half.argmax(1)] == dynamic.labels)),
            "dg_online_100": float(np.mean(classes[whole.argmax(1)] == dynamic.labels))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=None, help="UC2017 data directory (default: data discovery)")
    parser.add_argument("--users", type=int, nargs="+", default=[5, 6, 7], help="UC2017 subjects left out")
    parser.add_argument("--per-class", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the results here")
    parser.add_argument("--work", default=None, metavar="DIR",
                        help="keep the base and enrolled models here (default: a temporary directory, removed at the "
                             "end)")
    args = parser.parse_args()
    return in_work_dir(run, args, "bench_enroll_")


def in_work_dir(run, args, prefix: str) -> int:
    """``run(args, directory)`` in ``args.work`` (kept), or in a temporary directory removed at the end."""
    if args.work:
        Path(args.work).mkdir(parents=True, exist_ok=True)
        return run(args, Path(args.work))
    with tempfile.TemporaryDirectory(prefix=prefix) as work:
        return run(args, Path(work))


def run(args, root: Path) -> int:
    """Every user's base, enrolment variants and their accuracy, with the models under ``root``."""
    static_all, unseen_dg, pairs = unseen_users(args.data, args.seed, args.users)
    rows = []
    for user, dg_user in pairs:
        base = root / f"base_{user}"
        t0 = time.perf_counter()
        with threadpool_limits(1, user_api="blas"):
            train_deployable(args.data, base, seed=args.seed, progress=False, log=lambda *_: None,
                             exclude_subjects=[user])
        print(f"user {user} / DG {dg_user}: base models trained in {time.perf_counter() - t0:.0f} s", flush=True)
        st = static_all.subset(static_all.subjects == user)
        dg = unseen_dg.subset(unseen_dg.subjects == dg_user)
        order_s, order_d = enrolment_picks(st, dg, args.per_class, args.seed, user, dg_user)
        kmax = max(args.per_class)
        eval_s = st.subset(np.setdiff1d(np.arange(len(st)), order_s[kmax]))
        eval_d = dg.subset(np.setdiff1d(np.arange(len(dg)), order_d[kmax]))
        rows.append({"user": user, "dg_user": int(dg_user), "per_class": 0, "variant": "none",
                     **measure(load_deployed(base), eval_s, eval_d)})
        print(json.dumps(rows[-1]), flush=True)
        for k in args.per_class:
            samples = UserSamples(st.subset(order_s[k]), dg.subset(order_d[k]), f"user {user} / {dg_user}")
            for name, params in VARIANTS.items():
                out = root / f"enrolled_{user}_{k}_{name.replace(' ', '_')}"
                record = enroll(base, samples, out, params, log=lambda *_: None)
                forget = {r: a["base"] - a["enrolled"] for r, a in record["holdout_accuracy_training_subjects"].items()}
                rows.append({"user": user, "dg_user": int(dg_user), "per_class": k, "variant": name,
                             **measure(load_deployed(out), eval_s, eval_d), "compute_s": record["compute_s"],
                             "compute_cpu_s": record["compute_cpu_s"], "rederive_s": record["rederive_s"], "training_drop": forget,
                             "training_holdout": record["holdout_accuracy_training_subjects"]})
                print(json.dumps(rows[-1]), flush=True)
    print_table(rows)
    if args.json:
        write_text_atomic(args.json, json.dumps(rows, indent=1) + "\n")
    return 0


def print_table(rows) -> None:
    print("\nmean over users (accuracy % on the users' other samples; DG on SYNTHETIC performers)")
    print(f"{'samples/class':>13} {'variant':<13} {'SG':>6} {'DG full':>8} {'DG 50%':>7} {'DG 100%':>8} "
          f"{'max drop sg/dgo/dgf (pt)':>25} {'compute s, wall / CPU (max)':>28}")
    keys = sorted({(r["per_class"], r["variant"]) for r in rows})
    for k, name in keys:
        sel = [r for r in rows if r["per_class"] == k and r["variant"] == name]
        mean = {m: 100 * np.mean([r[m] for r in sel]) for m in ("sg", "dg_full", "dg_online_50", "dg_online_100")}
        drop = ("/".join(f"{100 * max(r['training_drop'][role] for r in sel):+.1f}"
                         for role in ("sg", "dg_online", "dg_full")) if k else "-")
        compute = f"{max(r['compute_s'] for r in sel):.1f} / {max(r['compute_cpu_s'] for r in sel):.1f}" if k else "-"
        print(f"{k:>13} {name:<13} {mean['sg']:6.1f} {mean['dg_full']:8.1f} {mean['dg_online_50']:7.1f} "
              f"{mean['dg_online_100']:8.1f} {drop:>25} {compute:>28}")
    print("per user, SG %: " + "; ".join(
        f"{u}: " + ", ".join(f"{r['variant']}/{r['per_class']} {100 * r['sg']:.1f}" for r in rows if r["user"] == u)
        for u in sorted({r["user"] for r in rows})))
    print("targets: " + "; ".join(f"{k} {v}" for k, v in TARGETS.items()))


if __name__ == "__main__":
    raise SystemExit(main())
