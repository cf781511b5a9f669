"""Closed-loop task success with the simulated operator (issue 10): breakfast by unseen operators.

Each run is ``scripts/run_pipeline.sh --operator TASK --seed S`` at real time (the graph's nodes
run on wall time: the operator cannot go faster), per condition: ``real``, the recognition nodes
with the models; ``enrolled``, with the models enrolled for the run's operator (scripts/
enroll_operator.sh: the guided session params/scenarios/enrollment.yaml performed by that
operator, then ``gesture-hri enroll --bag --prompts``; into ``RUN_ROOT/models-enrolled-<user>``,
reused while up to date); ``perfect``, perfect recognition (``--perfect``: the operator publishes
the decisions of what it performs; the floor). Operators the models never saw: UC2017 static subjects left out
of training (``--users``, default 5 6 7, models from ``gesture-hri train --exclude-subjects 5 6
7``), one per run in turn, with synthetic DG performers of generator seed 1 (the models' DG
training set is seed 0's). Prints success rate, completion time (median, worst), repeats and
wrong commands per task, and the recognition numbers of the runs.

Usage: .venv/bin/python bench/task.py --models models-unseen-5-6-7 [--seeds 0 1 ... 9] [--users 5 6 7]
       [--conditions real enrolled perfect] [--task breakfast] [--run-root runs/bench-task] [--json OUT]
       [--domain-id N]
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from gesture_hri.atomic_io import write_text_atomic

REPO = Path(__file__).resolve().parents[1]


def result_of(condition: str, seed: int, user: int, rc: int, wall: float, run_dir: Path) -> dict:
    """One run's numbers, summarised afresh from its record.json (the summary's current definitions)."""
    from gesture_hri.pipeline.summary import RunRecord, summarize

    if not (run_dir / "record.json").exists():
        return {"condition": condition, "seed": seed, "user": user, "rc": rc, "wall_s": wall, "task": None}
    summary = summarize(RunRecord.load(run_dir / "record.json"))
    g = summary["gestures"]
    return {"condition": condition, "seed": seed, "user": user, "rc": rc, "wall_s": wall,
            "task": summary.get("task"), "f1": g.get("f1"), "recall": g.get("recall"),
            "precision": g.get("precision"),
            "stale_commands": summary["robot"]["status_codes"].get("STALE_COMMAND", 0)}


def models_dir(models: str) -> Path:
    """``--models`` as given, else relative to the repository."""
    return Path(models) if (Path(models) / "deployed.json").exists() else REPO / models


_ENROLLED: dict[int, Path] = {}  # user -> enrolled models of this benchmark run (enrolled once per user)


def enrolled_models(args, user: int) -> Path:
    """The models enrolled for ``user`` as the operator performs (scripts/enroll_operator.sh; reused while up
    to date): its guided session composed as the operator of the task's stream, user ``user``."""
    if user in _ENROLLED:
        return _ENROLLED[user]
    from gesture_hri.operator.session import operator_scenario
    from gesture_hri.operator.task import load_task

    root = Path(args.run_root).resolve()
    scenario = root / f"operator-{user}.yaml"
    text = yaml.safe_dump(operator_scenario(load_task(args.task), 0, subject=user), sort_keys=False)
    if not scenario.is_file() or scenario.read_text() != text:
        write_text_atomic(scenario, text)
    out = root / f"models-enrolled-{user}"
    with open(root / f"enroll-{user}.log", "w") as log:
        rc = subprocess.call([str(REPO / "scripts/enroll_operator.sh"), "--models",
                              str(models_dir(args.models).resolve()), "--scenario", str(scenario), "--out", str(out)],
                             stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    if rc != 0:
        raise RuntimeError(f"enrolment of user {user} failed (rc {rc}): see {root / f'enroll-{user}.log'}")
    _ENROLLED[user] = out
    return out


def run_once(args, condition: str, seed: int, user: int, run_dir: Path) -> dict:
    cmd = [str(REPO / "scripts/run_pipeline.sh"), "--operator", args.task, "--seed", str(seed),
           "--set", f"operator:subject:={user}", "--run-dir", str(run_dir), "--no-video",
           "--max-duration", str(args.max_duration)]
    if condition == "perfect":
        cmd += ["--perfect"]
    else:
        cmd += ["--models", str(enrolled_models(args, user) if condition == "enrolled" else args.models)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    started = time.monotonic()
    with open(run_dir.parent / f"{run_dir.name}.log", "w") as log:
        rc = subprocess.call(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    return result_of(condition, seed, user, rc, time.monotonic() - started, run_dir)


def table(results: list[dict]) -> str:
    lines = ["| measure | " + " | ".join(c for c in CONDITIONS if any(r["condition"] == c for r in results)) + " |",
             "|---|" + "---|" * sum(any(r["condition"] == c for r in results) for c in CONDITIONS)]
    rows = {}
    for c in CONDITIONS:
        runs = [r for r in results if r["condition"] == c]
        if not runs:
            continue
        tasks = [r["task"] for r in runs if r["task"]]
        ok = [t for t in tasks if t["success"]]
        times = [t["completion_s"] for t in ok]
        rows.setdefault("runs", []).append(str(len(runs)))
        rows.setdefault("task success", []).append(f"{len(ok)} / {len(runs)} ({100 * len(ok) / len(runs):.0f} %)")
        rows.setdefault("completion s, median / worst (successful runs)", []).append(
            f"{np.median(times):.0f} / {max(times):.0f}" if times else "-")
        rows.setdefault("gestures performed per task, median", []).append(
            f"{np.median([t['gestures_performed'] for t in tasks]):.0f}" if tasks else "-")
        rows.setdefault("repeats per task, median / max", []).append(
            f"{np.median([t['repeats'] for t in tasks]):.0f} / {max(t['repeats'] for t in tasks)}" if tasks else "-")
        rows.setdefault("wrong commands executed per task, median / max", []).append(
            f"{np.median([t['wrong_commands'] for t in tasks]):.0f} / {max(t['wrong_commands'] for t in tasks)}"
            if tasks else "-")
        rows.setdefault("wrong-way stops per task, median / max", []).append(
            f"{np.median([t['wrong_way_stops'] for t in tasks]):.0f} / {max(t['wrong_way_stops'] for t in tasks)}"
            if tasks else "-")
        f1 = [r["f1"] for r in runs if r.get("f1") is not None]
        rows.setdefault("gesture F1 (mean)", []).append(f"{np.mean(f1):.3f}" if f1 else "-")
        rows.setdefault("robot path m, median", []).append(
            f"{np.median([t['path_length_m'] for t in tasks]):.2f}" if tasks else "-")
        failed = [f"seed {r['seed']}: " + (", ".join(r["task"]["gave_up"]) or "not done") if r["task"] else
                  f"seed {r['seed']}: no summary (rc {r['rc']})" for r in runs if not (r["task"] and r["task"]["success"])]
        rows.setdefault("failures", []).append("; ".join(failed) or "-")
    lines += [f"| {name} | " + " | ".join(values) + " |" for name, values in rows.items()]
    return "\n".join(lines)


CONDITIONS = ("real", "enrolled", "perfect")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="models-unseen-5-6-7",
                        help="models trained without --users (gesture-hri train --exclude-subjects ...)")
    parser.add_argument("--task", default="breakfast")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--users", type=int, nargs="+", default=[5, 6, 7])
    parser.add_argument("--conditions", nargs="+", choices=CONDITIONS, default=list(CONDITIONS))
    parser.add_argument("--run-root", default="runs/bench-task")
    parser.add_argument("--max-duration", type=float, default=900.0)
    parser.add_argument("--domain-id", type=int, default=77,
                        help="ROS domain of the runs (outside the tests' 120-219)")
    parser.add_argument("--json", default=None)
    parser.add_argument("--report", action="store_true",
                        help="run nothing: summarise the runs already in --run-root (<condition>-seed<N>)")
    args = parser.parse_args(argv)
    if args.report:
        results = []
        for condition in args.conditions:
            for seed in args.seeds:
                run_dir = Path(args.run_root) / f"{condition}-seed{seed}"
                if (run_dir / "record.json").exists():
                    results.append(result_of(condition, seed, args.users[seed % len(args.users)], 0, 0.0, run_dir))
        print(table(results))
        if args.json:
            write_text_atomic(args.json, json.dumps(results, indent=2))
        return 0
    if {"real", "enrolled"} & set(args.conditions) and not (models_dir(args.models) / "deployed.json").exists():
        print(f"bench/task.py: no models in {args.models} (train: gesture-hri train --exclude-subjects "
              f"{' '.join(map(str, args.users))} --out {args.models})", file=sys.stderr)
        return 2
    root = Path(args.run_root)
    root.mkdir(parents=True, exist_ok=True)
    results = []
    for seed in args.seeds:
        user = args.users[seed % len(args.users)]
        for condition in args.conditions:
            try:
                result = run_once(args, condition, seed, user, root / f"{condition}-seed{seed}")
            except RuntimeError as exc:  # an enrolment failed: its log says why
                print(f"bench/task.py: {exc}", file=sys.stderr)
                return 1
            results.append(result)
            t = result["task"]
            print(f"{condition:7s} seed {seed} user {user}: " + (
                f"{'success' if t['success'] else 'FAILED'}, {t['completion_s']} s, {t['gestures_performed']} gestures, "
                f"{t['repeats']} repeats, {t['wrong_commands']} wrong commands, F1 {result['f1']}"
                if t else f"no summary (rc {result['rc']})") + f" [{result['wall_s']:.0f} s wall]", flush=True)
            if args.json:
                write_text_atomic(args.json, json.dumps(results, indent=2))
    print()
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
