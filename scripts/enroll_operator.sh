#!/usr/bin/env bash
# Enrol the performers of a scenario before it runs (used by scripts/demo.sh): compose the
# guided enrolment session (default params/scenarios/enrollment.yaml: every gesture twice,
# about 2 min 15 s) as performed by the scenario's subjects (its subjects, dg_subjects and
# synthetic_seed), then adapt the models to them with
# `gesture-hri enroll --models BASE --bag OUT-session --prompts PROMPTS --out OUT`.
# OUT is reused when it was enrolled from BASE after BASE was last trained and after its
# session scenario (OUT-session.yaml, rewritten only when it changes) was written.
#
#   scripts/enroll_operator.sh --models BASE --scenario S --out OUT [--prompts P] [--data DIR]
#
#   --models BASE   base models directory (gesture-hri train)
#   --scenario S    scenario (name in params/scenarios/ or a file) whose performers enrol
#   --out OUT       enrolled models directory; the session bag goes to OUT-session
#   --prompts P     prompt schedule of the session (default: enrollment)
#   --data DIR      UC2017 data directory for composing (default: data discovery)
#
# Exit status: 0 enrolled (or reused), 2 bad arguments, 1 compose or enroll failed.
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

die() { echo "enroll_operator: $*" >&2; exit 2; }
BASE="" SCENARIO="" OUT="" PROMPTS=enrollment DATA=""
while [ $# -gt 0 ]; do
  case "$1" in
    --models) BASE="${2:?--models needs a value}"; shift 2 ;;
    --scenario) SCENARIO="${2:?--scenario needs a value}"; shift 2 ;;
    --out) OUT="${2:?--out needs a value}"; shift 2 ;;
    --prompts) PROMPTS="${2:?--prompts needs a value}"; shift 2 ;;
    --data) DATA="${2:?--data needs a value}"; shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[ -n "$BASE" ] && [ -n "$SCENARIO" ] && [ -n "$OUT" ] || die "--models, --scenario and --out are required"
[ -f "$BASE/deployed.json" ] || die "$BASE: no trained models (gesture-hri train --out $BASE)"
GH="$VENV/bin/gesture-hri"
SESSION="$OUT-session"

# The session scenario: the prompts performed by the scenario's performers; written only when it changes.
# Prints "reuse" when OUT is up to date (enrolled from BASE after BASE was trained, from this session).
STATE="$("$VENV/bin/python" - "$SCENARIO" "$PROMPTS" "$SESSION.yaml" "$BASE" "$OUT" <<'EOF'
import json, os, sys
from pathlib import Path
import yaml
from gesture_hri.online.offline import load_variant, scenario_variant
from gesture_hri.stream.scenario import ScenarioError
scenario, prompts, target, base, out = sys.argv[1:]
try:
    performers = scenario_variant(scenario)
    performed_by = {k: performers.get(k) for k in ("subjects", "dg_subjects", "synthetic_seed")}
    variant = scenario_variant(prompts, **performed_by)
    load_variant(prompts, **performed_by)
except (ScenarioError, OSError, KeyError) as exc:
    sys.exit(f"enroll_operator: {exc}")
text = f"# {prompts} as performed by the subjects of {scenario} (scripts/enroll_operator.sh)\n" + yaml.safe_dump(variant, sort_keys=False)
target = Path(target)
changed = not target.is_file() or target.read_text() != text
if changed:
    tmp = target.with_name(f".{target.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, target)
record = Path(out) / "enrollment.json"
try:
    fresh = (json.loads(record.read_text())["base"] == str(Path(base).resolve())
             and record.stat().st_mtime >= max((Path(base) / "deployed.json").stat().st_mtime,
                                               target.stat().st_mtime))
except (OSError, ValueError, KeyError):
    fresh = False
print("reuse" if fresh else "enrol", " ".join(map(str, variant["subjects"])))
EOF
)" || exit 2
read -r ACTION SUBJECTS <<<"$STATE"
if [ "$ACTION" = reuse ]; then
  echo "[enroll] $OUT is up to date (enrolled from $BASE, session $SESSION): reusing it"
  exit 0
fi
echo "[enroll] guided enrolment session ($PROMPTS) performed by subject(s) $SUBJECTS of $SCENARIO: composing $SESSION"
"$GH" compose --scenario "$SESSION.yaml" ${DATA:+--data "$DATA"} --out "$SESSION" --overwrite > "$SESSION.log" 2>&1 \
  || { tail -n 5 "$SESSION.log" >&2; echo "enroll_operator: compose failed (log: $SESSION.log)" >&2; exit 1; }
echo "[enroll] gesture-hri enroll --models $BASE --bag $SESSION --prompts $PROMPTS --out $OUT"
"$GH" enroll --models "$BASE" --bag "$SESSION" --prompts "$PROMPTS" --out "$OUT" --overwrite \
  || { echo "enroll_operator: enroll failed" >&2; exit 1; }
