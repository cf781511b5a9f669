"""Online-recognition benchmark (issue 4): segmentation, event F1, false activations, earliness, latency.

Composes streams of the default scenario from subjects the models did not see
(static subjects 6 and 7; synthetic DG subjects of seed 1, while the DG models
are trained on the seed-0 set), scores them offline through the pipeline, and one
of them live through the node graph at real time (`gesture-hri score-stream`).
Prints the results next to the issue's targets.

Enrolment section (issue 9, ``--sections enrolment``): UC2017 static subjects left
out of training (default 5, 6, 7), each paired with an unseen SYNTHETIC DG performer
(`bench/enrollment.py`: `unseen_users`), one base models directory trained without
all of them (`train_deployable(exclude_subjects=...)`, as `gesture-hri train
--exclude-subjects`). Per user, composed streams of the scenario (the same seeds)
from the user's samples that are not enrolment samples, scored as `gesture-hri
score-stream --offline` does, with the base models and after `enroll` from 1 and 2
samples per class. The enrolment data are guided sessions (mode b, `enroll --bag
--prompts`): the enrolment scenario with every class once, composed as performed by
the user from the j-th enrolment sample of each class; k samples per class = the
first k sessions, cut by the live segmentation and matched to the prompts by the
code of `enroll --bag`. A session the enrolment's checks refuse is performed again
(another prompt order; counted); classes a session missed keep the base's data (listed).
Results of a run: docs/online.md, "Enrolment results".

Models: ``--models DIR``, or (default) deployable models trained here with the
static subjects 6 and 7 held out (`make_deployable`, as `gesture-hri train`: with the
samples cut from segmented streams of the training subjects, unless ``--no-segmented``).

Usage: .venv/bin/python bench/online.py [--models DIR] [--seeds 31 32 33 34 35 36] [--no-live] [--no-segmented]
       [--domain-id N] [--sections streams enrolment] [--users 5 6 7] [--per-class 1 2] [--dg-offset K] [--enrol-base DIR]
       [--quick] [--json OUT]

params/decision.yaml must be calibrated for models of this configuration
(`gesture-hri calibrate --decision --models DIR`).
"""
import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch loads (see gesture_hri/cli/enroll_cmd.py)

import argparse  # noqa: E402
import contextlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from enrollment import enrolment_picks, in_work_dir, measure, unseen_users  # noqa: E402 (bench/enrollment.py)

from gesture_hri.atomic_io import write_text_atomic  # noqa: E402
from gesture_hri.cli.enroll_cmd import session_user  # noqa: E402
from gesture_hri.cli.main import main as cli_main  # noqa: E402
from gesture_hri.data.locate import find_data_dir, static_file  # noqa: E402
from gesture_hri.recognition.deployed import load_deployed  # noqa: E402
from gesture_hri.recognition.enrollment import (EnrollmentError, EnrollmentParams, UserSamples,  # noqa: E402
                                                check_agreement, enroll)
from gesture_hri.data.uc2017 import DG_CLASS_NAMES, SG_CLASS_NAMES, DynamicSet, StaticSet, load_static  # noqa: E402
from gesture_hri.online.enrollment_session import SessionError  # noqa: E402
from gesture_hri.online.offline import scenario_variant  # noqa: E402
from gesture_hri.online.scoring import stratified_interval  # noqa: E402
from gesture_hri.recognition.training import (dynamic_training_set, make_deployable, role_training_data,  # noqa: E402
                                              segmented_training_samples, train_deployable, write_index,
                                              INDEX_FILE)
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
    """`gesture-hri score-stream --json` of ``bag``: offline in this process, live in a subprocess."""
    args = ["score-stream", "--bag", str(bag), "--models", str(models),
            "--segmentation", str(REPO / "params/segmentation.yaml"), "--decision", str(REPO / "params/decision.yaml"),
            "--domain-id", str(domain_id), "--json"] + (["--offline"] if offline else [])
    if offline:
        with contextlib.redirect_stdout(io.StringIO()) as buf:
            if cli_main(args) != 0:
                raise RuntimeError(f"score-stream failed on {bag}")
        text = buf.getvalue()
    else:
        text = subprocess.run([sys.executable, "-m", "gesture_hri.cli.main", *args], capture_output=True, text=True,
                              cwd=REPO, check=True).stdout
    return json.loads(text[text.index("{"):])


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
    # six streams per user (three until 2026-12-24): seeds 31-33 and 34-36 judged one change +0.023 and 0.000 in F1
    ap.add_argument("--seeds", nargs="+", type=int, default=[31, 32, 33, 34, 35, 36])
    ap.add_argument("--scenario", default="default", help="scenario name or file (default: default)")
    ap.add_argument("--no-live", action="store_true", help="skip the live (real-time) run")
    ap.add_argument("--no-segmented", action="store_true",
                    help="train the held-out models and the enrolment base on clean samples only (no segmented "
                         "streams, no NG class)")
    ap.add_argument("--domain-id", type=int, default=58, help="ROS_DOMAIN_ID of the live run (default 58)")
    ap.add_argument("--sections", nargs="+", choices=("streams", "enrolment"), default=["streams", "enrolment"],
                    help="streams: the models' own unseen-subject streams (+ live run); enrolment: unseen users "
                         "without and with enrolment (default: both)")
    ap.add_argument("--users", type=int, nargs="+", default=[5, 6, 7], help="enrolment: UC2017 users left out")
    ap.add_argument("--per-class", type=int, nargs="+", default=[1, 2], help="enrolment: samples per class")
    ap.add_argument("--dg-offset", type=int, default=0, metavar="K",
                    help="enrolment: pair the users with the unseen synthetic DG performers after the first K "
                         "(default 0: 113-115; 8: 121-123), a set to choose options on")
    ap.add_argument("--enrol-base", default=None,
                    help="enrolment: base models trained without the users (default: train them here)")
    ap.add_argument("--base-per-user", action="store_true",
                    help="enrolment: one base per user, trained here without that user only (each UC2017 subject "
                         "left out in turn, e.g. --users 1 2 3 4 5 6 7), instead of one base without all of them")
    ap.add_argument("--quick", action="store_true", help="one stream per user (the first seed), no live run")
    ap.add_argument("--json", default=None, metavar="OUT", help="also write the results to this JSON file")
    ap.add_argument("--work", default=None, metavar="DIR",
                    help="keep the streams, base and enrolled models here (default: a temporary directory, removed "
                         "at the end)")
    args = ap.parse_args()
    if args.base_per_user and args.enrol_base:
        ap.error("--base-per-user trains its bases: not with --enrol-base")
    if args.quick:
        args.seeds, args.no_live = args.seeds[:1], True
    return in_work_dir(run, args, "bench_online_")


def run(args, work: Path) -> int:
    """The sections of ``args`` with their files under ``work``."""
    results = {}
    if "enrolment" in args.sections:
        results["enrolment"] = enrolment_section(args, work)
    if "streams" not in args.sections:
        write_json(args.json, results)
        return 0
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
    spread = intervals([offline])
    earliness = [r["earliness_median"] for r in offline if r["early_commits"]]
    early_ok = [r["early_correct_fraction"] for r in offline if r["early_commits"]]
    rows = [("segmentation accuracy", f"{100 * pool['segmentation']:.2f} % (over {100 * pool['over']:.2f} %, "
                                      f"under {100 * pool['under']:.2f} %)"),
            ("event F1", f"{pool['f1']:.3f} (precision {pool['precision']:.3f}, recall {pool['recall']:.3f}; "
                         f"95 % interval over the streams {span(spread['f1'])})"),
            ("false activations", f"{pool['fa']} in {pool['idle_min']:.1f} min = "
                                  f"{10 * pool['fa'] / max(pool['idle_min'], 1e-9):.2f} / 10 min"),
            ("earliness", f"median {100 * np.median(earliness):.0f} % over {pool['early']} early commits"
             if earliness else "no early commits"),
            ("early commits correct", f"{100 * np.mean(early_ok):.0f} %" if early_ok else "-"),
            ("DG decided correctly",
             f"{pool['dg_ok']} of {pool['dg']} = {100 * pool['dg_ok'] / max(pool['dg'], 1):.1f} % (95 % interval "
             f"{span(spread['dg'], 100, '{:.1f} %', pool['dg'] - pool['dg_ok'])})"),
            ("transitions accepted", f"{pool['ng_accepted']} of {pool['ng']} non-gesture blocks = "
                                     f"{100 * pool['ng_accepted'] / max(pool['ng'], 1):.1f} % (95 % interval "
                                     f"{span(spread['ng'], 100, '{:.1f} %', pool['ng_accepted'])})")]
    if not args.no_live:
        live = score(bags[0], models, offline=False, domain_id=args.domain_id)
        rows += [("latency p99", f"{live['latency_ms_p99']:.1f} ms (p50 {live['latency_ms_p50']:.1f} ms), live, "
                                 f"seed {args.seeds[0]}: F1 {live['f1']:.3f}"),
                 ("dropped frames", f"{live['frames_dropped']} of {live['frames_in']} (live)")]
    print(f"\n{'metric':<24}{'target':<18}measured")
    for name, value in rows:
        print(f"{name:<24}{TARGETS[name]:<18}{value}")
    results["streams"] = {"pooled": pool, "interval_95": spread, "streams": offline, "rows": dict(rows)}
    write_json(args.json, results)
    return 0


def write_json(path, results) -> None:
    if path:
        write_text_atomic(path, json.dumps(results, indent=1, default=float) + "\n")


# -- enrolment (issue 9) -------------------------------------------------------------------------------------------

ENROL_TARGETS = {"event F1": ">= 0.93 / >= 0.97 (2 per class)", "DG decided correctly": ">= 90 % / >= 95 %",
                 "false activations": "<= 1 / 10 min", "transitions accepted": "<= 1 %",
                 "SG, user's other samples": "- / >= 98 % (2 per class)", "adaptation compute": "<= 30 s on 2 cores",
                 "forgetting (max drop)": "<= 1 point (+ = worse)"}


SHORT = {"sg": "sg", "dg_online": "dgo", "dg_full": "dgf"}


def session_once(user: int, dg_user: int, seed: int) -> dict:
    """The enrolment scenario with every class once (prompts shuffled by ``seed``), performed by the user.

    It opens with an SG24 pose (as breakfast.yaml does): the live segmentation takes no static
    sample before the hand first moves, so the first prompt of a session is never matched, and
    with every class once its class would have no sample.
    """
    variant = scenario_variant("enrollment", subjects=[user], dg_subjects=[dg_user], seed=seed)
    once = [{**e, "repeat": 1} if "repeat" in e else e for e in variant["sequence"]]
    variant["sequence"] = [once[0], {"static": "SG24"}, *once[1:]]
    return variant


def guided_session(base, user, dg_user, j, static, dynamic, work, seg, tries: int = 3):
    """(samples, report) of guided session ``j`` performed by the user from ``static`` / ``dynamic`` samples.

    A session that `enroll` would refuse (too few prompts matched, labels the base models
    find unlikely: the blocks matched to the wrong prompts) is performed again, with
    another prompt order, as a user would be asked to; the report counts the retakes.
    """
    index = json.loads((Path(base) / INDEX_FILE).read_text())
    for attempt in range(tries):
        prompts = session_once(user, dg_user, seed=j + 100 * attempt)
        bag = work / f"user{user}_session_{j}_{attempt}"
        write_stream_bag(compose(prompts, static_set=static, dynamic_set=dynamic), bag)
        with contextlib.redirect_stderr(io.StringIO()) as log:
            try:
                samples, report = session_user(bag, prompts, seg)
                check_agreement(base, index, samples, EnrollmentParams(min_per_class=0))
            except (EnrollmentError, SessionError) as exc:
                print(f"user {user} / DG {dg_user}: session {j}, take {attempt + 1} refused ({exc}): performed "
                      f"again", flush=True)
                continue
        print(f"user {user} / DG {dg_user}: session {j}, take {attempt + 1}: {log.getvalue().splitlines()[0]}",
              flush=True)
        return samples, {**report, "retakes": attempt}
    raise RuntimeError(f"user {user}: session {j} refused {tries} times")


def missing_classes(user: UserSamples) -> list[str]:
    """The classes the user's samples lack."""
    counts = user.counts()
    return [c for kind, names in (("static", SG_CLASS_NAMES), ("dynamic", DG_CLASS_NAMES)) for c in names
            if c not in counts.get(kind, {})]


def merged(parts, source: str) -> UserSamples:
    """The samples of several sessions as one user's samples."""
    static = [p.static for p in parts if p.static is not None]
    dynamic = [p.dynamic for p in parts if p.dynamic is not None]
    return UserSamples(
        StaticSet(np.concatenate([d.frames for d in static]), np.concatenate([d.labels for d in static]),
                  np.concatenate([d.subjects for d in static]), None) if static else None,
        DynamicSet([x for d in dynamic for x in d.samples], np.concatenate([d.labels for d in dynamic]),
                   np.concatenate([d.subjects for d in dynamic]), None, class_names=dynamic[0].class_names)
        if dynamic else None, source)


def train_base(out: Path, users, segmented: bool = True) -> Path:
    t0 = time.perf_counter()
    with threadpool_limits(1, user_api="blas"):
        train_deployable(None, out, seed=0, progress=False, log=lambda *_: None, exclude_subjects=list(users),
                         segmented=segmented)
    print(f"base models without subjects {list(users)} trained in {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def enrolment_section(args, work: Path) -> dict:
    """Unseen users: their streams scored with the base models and after enrolment from k samples per class."""
    static_all, unseen_dg, pairs = unseen_users(None, 0, args.users, args.dg_offset)
    if args.base_per_user:  # trained in the loop, each without its user
        shared, described = None, "one base per user, each without that user only"
    else:
        shared = Path(args.enrol_base) if args.enrol_base else train_base(work / "base", args.users,
                                                                         not args.no_segmented)
        described = f"one base without all of them: {shared}"
    ks = sorted(set(args.per_class))
    seg = REPO / "params/segmentation.yaml"
    streams = {0: [], **{k: [] for k in ks}}  # condition -> per user, the score-stream results of its streams
    users = []
    for user, dg_user in pairs:
        base = shared or train_base(work / f"base_without_{user}", [user], not args.no_segmented)
        st = static_all.subset(static_all.subjects == user)
        dg = unseen_dg.subset(unseen_dg.subjects == dg_user)
        order_s, order_d = enrolment_picks(st, dg, range(max(ks) + 1), 0, user, dg_user)
        rest_s = st.subset(np.setdiff1d(np.arange(len(st)), order_s[max(ks)]))
        rest_d = dg.subset(np.setdiff1d(np.arange(len(dg)), order_d[max(ks)]))
        bags = []
        for seed in args.seeds:
            stream = compose(scenario_variant(args.scenario, subjects=[user], dg_subjects=[dg_user], seed=seed),
                             static_set=rest_s, dynamic_set=rest_d)
            bags.append(work / f"user{user}_stream_{seed}")
            write_stream_bag(stream, bags[-1])
        sessions = []
        for j in range(1, max(ks) + 1):  # session j: the j-th enrolment sample of each class
            pick_s, pick_d = np.setdiff1d(order_s[j], order_s[j - 1]), np.setdiff1d(order_d[j], order_d[j - 1])
            sessions.append(guided_session(base, user, dg_user, j, st.subset(pick_s), dg.subset(pick_d), work, seg))
        record = {"user": user, "dg_user": dg_user, "streams": len(bags), "conditions": {}}
        for k in [0] + ks:
            if k == 0:
                models, enrolled = base, None
            else:
                models = work / f"enrolled_{user}_{k}"
                user_samples = merged([s for s, _ in sessions[:k]], f"user {user} / DG {dg_user}, {k} sessions")
                # prompts the session did not match leave classes without a sample: those keep the base's data
                # (as `enroll --allow-missing-classes`), and the bench says which
                enrolled = enroll(base, user_samples, models, EnrollmentParams(min_per_class=0), log=lambda *_: None)
            scores = [score(b, models, offline=True) for b in bags]
            streams[k].append(scores)
            entry = {"user": user, "per_sample": measure(load_deployed(models), rest_s, rest_d),
                     "pooled": pooled(scores)}
            if enrolled is not None:
                entry.update(compute_s=enrolled["compute_s"], compute_cpu_s=enrolled["compute_cpu_s"],
                             rederive_s=enrolled["rederive_s"], user_samples=enrolled["user_samples"],
                             training_holdout=enrolled["holdout_accuracy_training_subjects"],
                             session_matched=[f"{r['matched']}/{r['prompts']}" for _, r in sessions[:k]],
                             session_retakes=sum(r["retakes"] for _, r in sessions[:k]),
                             classes_without_sample=missing_classes(user_samples))
            record["conditions"][k] = entry
            print(f"user {user}, {k} per class: F1 {entry['pooled']['f1']:.3f}, SG other samples "
                  f"{100 * entry['per_sample']['sg']:.1f} %" + (f", compute {entry['compute_s']:.1f} s, classes "
                                                               f"without a sample {entry['classes_without_sample']}"
                                                               if k else ""), flush=True)
        users.append(record)
    summary = {k: enrolment_summary(streams[k], [u["conditions"][k] for u in users]) for k in [0] + ks}
    print_enrolment(summary, pairs, described, users, args)
    return {"base": "per user" if shared is None else str(shared),
            "base_excludes": "its user" if shared is None else list(args.users), "seeds": args.seeds,
            "enrolment_data": "mode b", "summary": summary, "users": users}


def intervals(groups) -> dict:
    """95 % bootstrap intervals of the pooled event F1, DG fraction and transitions accepted over ``groups`` of
    streams (each group resampled on its own: `stratified_interval`; nan with one stream per group)."""
    def fraction(ok: str, n: str):
        def statistic(results):
            pool = pooled(results)
            return pool[ok] / max(pool[n], 1)
        return statistic

    return {"f1": stratified_interval(groups, lambda results: pooled(results)["f1"]),
            "dg": stratified_interval(groups, fraction("dg_ok", "dg")),
            "ng": stratified_interval(groups, fraction("ng_accepted", "ng"))}


def span(low_high, scale: float = 1.0, fmt: str = "{:.3f}", observed: int | None = None) -> str:
    """An interval as text; "-" where it says nothing: one stream per group (nan), or a count of 0 observed
    (every resample 0 too: the rule of three bounds such a rate at about 3 / n, not at 0)."""
    if np.isnan(low_high).any() or observed == 0:
        return "-"
    return " - ".join(fmt.format(scale * v) for v in low_high)


def enrolment_summary(groups, entries) -> dict:
    """One condition pooled over the users' streams (``groups``: per user, its streams' results; event metrics,
    with bootstrap intervals over each user's streams) and averaged over users (the rest)."""
    scores = [r for g in groups for r in g]
    pool = pooled(scores)
    confusion = Counter()
    for r in scores:
        confusion.update({k: v for k, v in r["confusion"].items() if k.split("->")[0] != k.split("->")[1]})
    out = {**pool, "fa_per_10min": 10 * pool["fa"] / max(pool["idle_min"], 1e-9),
           "top_confusions": confusion.most_common(8), "interval_95": intervals(groups),
           "sg_other_samples": float(np.mean([e["per_sample"]["sg"] for e in entries])),
           "dg_full_other_samples": float(np.mean([e["per_sample"]["dg_full"] for e in entries]))}
    if "compute_s" in entries[0]:
        out.update(classes_without_sample={e["user"]: e["classes_without_sample"] for e in entries},
                   session_retakes={e["user"]: e["session_retakes"] for e in entries},
                   compute_s_max=max(e["compute_s"] for e in entries),
                   compute_cpu_s_max=max(e["compute_cpu_s"] for e in entries),
                   rederive_s_max=max(e["rederive_s"] for e in entries),
                   holdout={role: {"base": float(np.mean([e["training_holdout"][role]["base"] for e in entries])),
                                   "enrolled": float(np.mean([e["training_holdout"][role]["enrolled"]
                                                              for e in entries])),
                                   "max_drop": max(e["training_holdout"][role]["base"]
                                                   - e["training_holdout"][role]["enrolled"] for e in entries)}
                            for role in entries[0]["training_holdout"]})
    return out


def print_enrolment(summary, pairs, base: str, users, args) -> None:
    def pct(a, b):
        return f"{100 * a / b:.1f} % ({a}/{b})" if b else "-"

    interval = "  95 % interval"  # the row under a metric: its bootstrap interval
    rows = [
        ("event F1", lambda s: f"{s['f1']:.3f} (P {s['precision']:.3f}, R {s['recall']:.3f})"),
        (interval, lambda s: span(s["interval_95"]["f1"])),
        ("DG decided correctly", lambda s: pct(s["dg_ok"], s["dg"])),
        (interval, lambda s: span(s["interval_95"]["dg"], 100, "{:.1f} %", s["dg"] - s["dg_ok"])),
        ("false activations", lambda s: f"{s['fa']} = {s['fa_per_10min']:.2f} / 10 min"),
        ("transitions accepted", lambda s: pct(s["ng_accepted"], s["ng"])),
        (interval, lambda s: span(s["interval_95"]["ng"], 100, "{:.1f} %", s["ng_accepted"])),
        ("SG, user's other samples", lambda s: f"{100 * s['sg_other_samples']:.1f} %"),
        ("adaptation compute", lambda s: (f"{s['compute_s_max']:.1f} s (CPU {s['compute_cpu_s_max']:.1f}; "
                                          f"+{s['rederive_s_max']:.0f} s data)" if "compute_s_max" in s else "-")),
        ("forgetting (max drop)", lambda s: (" ".join(f"{SHORT[r]} {100 * h['max_drop']:+.1f}"
                                                      for r, h in s["holdout"].items()) + " pt"
                                             if "holdout" in s else "-")),
    ]
    names = {k: ("no enrolment" if k == 0 else f"{k} per class") for k in summary}
    print(f"\nENROLMENT: users (UC2017 static / SYNTHETIC DG) {pairs}, {len(args.seeds)} stream(s) each "
          f"(scenario {args.scenario}, seeds {args.seeds}); {base}; enrolment data: "
          f"guided sessions (mode b, enroll --bag --prompts), one per sample per class")
    print(f"{'metric':<26}{'target':<34}" + "".join(f"{names[k]:<34}" for k in summary))
    for name, fmt in rows:
        print(f"{name:<26}{ENROL_TARGETS.get(name, ''):<34}" + "".join(f"{fmt(s):<34}" for s in summary.values()))
    print("95 % intervals: percentile bootstrap over each user's streams, the users and their models fixed (the "
          "spread of the streams' gestures, not of other users); - where nothing varies")
    for k in summary:  # the spread over users
        pools = [u["conditions"][k]["pooled"] for u in users]
        f1 = [p["f1"] for p in pools]
        print(f"per user, {names[k]}: event F1 (DG decided correctly) " + ", ".join(
            f"{u['user']} {p['f1']:.3f} ({p['dg_ok']}/{p['dg']})" for u, p in zip(users, pools))
              + f"; F1 median {np.median(f1):.3f}, lowest {min(f1):.3f}")
    for k, s in summary.items():
        print(f"top confusions, {names[k]}: " + (", ".join(f"{c} x{n}" for c, n in s["top_confusions"]) or "none"))
        if "holdout" in s:
            print(f"sessions performed again (refused by the enrolment checks), {names[k]}: "
                  + "; ".join(f"user {u}: {n}" for u, n in s["session_retakes"].items()))
            print(f"classes without an enrolment sample (prompts the session missed), {names[k]}: "
                  + "; ".join(f"user {u}: {', '.join(c) or 'none'}" for u, c in s["classes_without_sample"].items()))
            print(f"training subjects' hold-out, {names[k]} (mean base -> enrolled): " + ", ".join(
                f"{r} {100 * h['base']:.1f} -> {100 * h['enrolled']:.1f} %" for r, h in s["holdout"].items()))


if __name__ == "__main__":
    sys.exit(main())
