"""Online-recognition benchmark (issue 4): segmentation, event F1, false activations, earliness, latency.

Composes streams of the default scenario from subjects the models did not see
(static subjects 6 and 7; synthetic DG subjects of seed 1, while the DG models
are trained on the seed-0 set), scores them offline through the pipeline, and one
of them live through the node graph at real time (`gesture-hri score-stream`).
Prints the results next to the issue's targets.

Models: ``--models DIR``, or (default) deployable models trained here with the
static subjects 6 and 7 held out (`make_deployable`, as `gesture-hri train`: with the
samples cut from segmented streams of the training subjects, unless ``--no-segmented``).

Usage: .venv/bin/python bench/online.py [--models DIR] [--seeds 31 32 33] [--no-live] [--no-segmented]
       [--domain-id N]

params/decision.yaml must be calibrated for models of this configuration
(`gesture-hri calibrate --decision --models DIR`).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from gesture_hri.data.locate import find_data_dir, static_file  # noqa: E402
from gesture_hri.data.uc2017 import load_static  # noqa: E402
from gesture_hri.online.offline import scenario_variant  # noqa: E402
from gesture_hri.recognition.training import (dynamic_training_set, make_deployable, role_training_data,  # noqa: E402
                                              segmented_training_samples, write_index)
from gesture_hri.stream.compose import compose  # noqa: E402
from gesture_hri.stream.stream_bag import write_stream_bag  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TEST_SUBJECTS, TEST_DG_SUBJECTS = [6, 7], [105, 106]
TARGETS = {"segmentation accuracy": ">= 98 %", "event F1": ">= 0.97", "false activations": "<= 1 / 10 min",
           "earliness": "median <= 60 %", "early commits correct": ">= 95 %", "latency p99": "<= 10 ms",
           "dropped frames": "0", "DG decided correctly": ">= 90 %", "transitions accepted": "<= 1 %"}


def train_held_out(out: Path, segmented: bool = True) -> Path:
    """Deployable models with the test subjects' static data held out (and never in the segmented streams)."""
    data_dir = find_data_dir()
    static = load_static(static_file(data_dir))
    static = static.subset(~np.isin(static.subjects, TEST_SUBJECTS))
    dynamic = dynamic_training_set(data_dir, seed=0)
    seg = segmented_training_samples(static, dynamic) if segmented else None
    for role, data in (("sg", static), ("dg_online", dynamic), ("dg_full", dynamic)):
        t0 = time.perf_counter()
        model = make_deployable(role)
        X, y, names = role_training_data(role, data.frames if role == "sg" else data.samples, data.labels,
                                         data.class_names, seg)
        model.fit(X, y)
        model.save(out / role, class_names=names, role=role, synthetic=bool(getattr(data, "synthetic", False)),
                   segmented_streams=seg.provenance() if seg else None)
        print(f"trained {role} ({type(model).__name__}) in {time.perf_counter() - t0:.0f} s")
    write_index(out)
    return out


def score(bag: Path, models: Path, offline: bool, domain_id: int = 58) -> dict:
    cmd = [sys.executable, "-m", "gesture_hri.cli.main", "score-stream", "--bag", str(bag), "--models", str(models),
           "--segmentation", str(REPO / "params/segmentation.yaml"), "--decision", str(REPO / "params/decision.yaml"),
           "--domain-id", str(domain_id), "--json"] + (["--offline"] if offline else [])
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, check=True)
    return json.loads(out.stdout[out.stdout.index("{"):])


def pooled(results) -> dict:
    tp = sum(r["true_positives"] for r in results)
    dec = sum(r["decisions"] for r in results)
    ev = sum(r["events"] for r in results)
    p, rc = tp / max(dec, 1), tp / max(ev, 1)
    frames = sum(r["segmentation"]["frames"] for r in results)
    return {"precision": p, "recall": rc, "f1": 2 * p * rc / (p + rc) if p + rc else 0.0,
            "segmentation": sum(r["segmentation"]["accuracy"] * r["segmentation"]["frames"] for r in results) / frames,
            "over": sum(r["segmentation"]["over_segmentation"] * r["segmentation"]["frames"] for r in results) / frames,
            "under": sum(r["segmentation"]["under_segmentation"] * r["segmentation"]["frames"] for r in results) / frames,
            "fa": sum(r["false_activations"] for r in results),
            "dg": sum(r["dynamic_events"] for r in results), "dg_ok": sum(r["dynamic_correct"] for r in results),
            "ng": sum(r["non_gesture_blocks"] for r in results),
            "ng_accepted": sum(r["non_gesture_accepted"] for r in results),
            "idle_min": sum(r["idle_transition_min"] for r in results),
            "early": sum(r["early_commits"] for r in results)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default=None, help="models directory (default: train held-out models here)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[31, 32, 33])
    ap.add_argument("--scenario", default="default", help="scenario name or file (default: default)")
    ap.add_argument("--no-live", action="store_true", help="skip the live (real-time) run")
    ap.add_argument("--no-segmented", action="store_true",
                    help="train the held-out models on clean samples only (no segmented streams, no NG class)")
    ap.add_argument("--json", default=None, help="also write the pooled offline results to this JSON file")
    ap.add_argument("--domain-id", type=int, default=58, help="ROS_DOMAIN_ID of the live run (default 58)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_online_"))
    models = Path(args.models) if args.models else train_held_out(work / "models", not args.no_segmented)
    bags = []
    for seed in args.seeds:
        stream = compose(scenario_variant(args.scenario, subjects=TEST_SUBJECTS, dg_subjects=TEST_DG_SUBJECTS,
                                          seed=seed))
        write_stream_bag(stream, work / f"stream_{seed}")
        bags.append(work / f"stream_{seed}")
    print(f"{len(bags)} streams of ~{stream.duration_s:.0f} s, static subjects {TEST_SUBJECTS}, DG subjects "
          f"{TEST_DG_SUBJECTS} ({stream.dynamic_source}); models {models}")
    offline = [score(b, models, offline=True) for b in bags]
    for seed, r in zip(args.seeds, offline):
        print(f"  seed {seed}: F1 {r['f1']:.3f}, segmentation {100 * r['segmentation']['accuracy']:.2f} %, "
              f"false activations {r['false_activations']}, confusion off-diagonal: "
              + ", ".join(f"{k} x{v}" for k, v in r["confusion"].items() if k.split('->')[0] != k.split('->')[1]))
    pool = pooled(offline)
    earliness = [r["earliness_median"] for r in offline if r["early_commits"]]
    early_ok = [r["early_correct_fraction"] for r in offline if r["early_commits"]]
    rows = [("segmentation accuracy", f"{100 * pool['segmentation']:.2f} % (over {100 * pool['over']:.2f} %, "
                                      f"under {100 * pool['under']:.2f} %)"),
            ("event F1", f"{pool['f1']:.3f} (precision {pool['precision']:.3f}, recall {pool['recall']:.3f})"),
            ("false activations", f"{pool['fa']} in {pool['idle_min']:.1f} min = "
                                  f"{10 * pool['fa'] / max(pool['idle_min'], 1e-9):.2f} / 10 min"),
            ("earliness", f"median {100 * np.median(earliness):.0f} % over {pool['early']} early commits"
             if earliness else "no early commits"),
            ("early commits correct", f"{100 * np.mean(early_ok):.0f} %" if early_ok else "-"),
            ("DG decided correctly",
             f"{pool['dg_ok']} of {pool['dg']} = {100 * pool['dg_ok'] / max(pool['dg'], 1):.1f} %"),
            ("transitions accepted", f"{pool['ng_accepted']} of {pool['ng']} non-gesture blocks = "
                                     f"{100 * pool['ng_accepted'] / max(pool['ng'], 1):.1f} %")]
    if args.json:
        Path(args.json).write_text(json.dumps({"pooled": pool, "streams": offline}, indent=1) + "\n")
    if not args.no_live:
        live = score(bags[0], models, offline=False, domain_id=args.domain_id)
        rows += [("latency p99", f"{live['latency_ms_p99']:.1f} ms (p50 {live['latency_ms_p50']:.1f} ms), live, "
                                 f"seed {args.seeds[0]}: F1 {live['f1']:.3f}"),
                 ("dropped frames", f"{live['frames_dropped']} of {live['frames_in']} (live)")]
    print(f"\n{'metric':<24}{'target':<18}measured")
    for name, value in rows:
        print(f"{name:<24}{TARGETS[name]:<18}{value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
