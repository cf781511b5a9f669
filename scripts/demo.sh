#!/usr/bin/env bash
# The main job: set up if needed, train the models if none are present, enrol the demo's
# operator (the breakfast scenario's first subject; scripts/enroll_operator.sh: the guided
# enrolment session params/scenarios/enrollment.yaml composed as performed by the operator, then
# `gesture-hri enroll --bag --prompts` into $MODELS-enrolled-<subject>, reused while up to date),
# then run the whole graph at real time with the simulated operator performing the breakfast task
# (params/tasks/breakfast.yaml; scripts/run_pipeline.sh --operator), with the enrolled models.
# Without the UC2017 static files (and no network to fetch them) it says so and runs on
# SYNTHETIC static gestures, with its models in models-synthetic/ instead of models/.
# Leaves in the run directory (runs/<timestamp>/): final_scene.png (iiwa_sim's camera),
# final_scene_hd.png (1280 x 720), run.mp4 (the run, a frame every 0.1 s, gestures written on it),
# task_timeline.png (goals, gestures, robot speed), trajectory.png (tool trajectory above the
# gesture timeline), summary.txt / summary.json (with the task's success, time, repeats), one log
# per node; it prints their paths. Extra arguments go to scripts/run_pipeline.sh (e.g. --run-dir DIR,
# --no-video, --seed N; the operator runs at real time, so no --rate).
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

# Bad arguments fail at once (exit 2), not after the set-up and the data fetch.
case " $* " in *" -h "*|*" --help "*) exec scripts/run_pipeline.sh --help ;; esac
scripts/run_pipeline.sh --operator breakfast "$@" --check-args || exit 2

echo "[demo] set-up"
scripts/setup.sh
source scripts/env.sh

# models/ with the UC2017 static files, models-synthetic/ without them (SYNTHETIC static gestures).
models_for_data() {
  "$VENV/bin/python" -c 'import sys
from gesture_hri.data.locate import DataNotFoundError
from gesture_hri.data.sources import default_models_dir
try:
    print(default_models_dir())
except DataNotFoundError as exc:
    sys.exit(f"[demo] {exc}")'
}
MODELS="$(models_for_data)" || exit 1
if [ "$MODELS" = models-synthetic ]; then
  echo "[demo] the UC2017 static-gesture files are not on this machine (see README: Data);"
  echo "[demo] fetching the public release into the user cache (gesture-hri data fetch)"
  if "$VENV/bin/gesture-hri" data fetch --timeout 10; then
    MODELS="$(models_for_data)" || exit 1
  else
    echo "[demo] could not fetch UC2017: running on SYNTHETIC static gestures instead"
    echo "[demo] (gesture_hri.data.synthetic_static, params/sg24_synthetic.yaml; models in models-synthetic/)."
    echo "[demo] For the real data put SG24_dataset_euler.h5 in \$UC2017_DIR and run again."
  fi
fi

# Base models: trained into $MODELS if there are none, or if they were trained on SYNTHETIC
# static data while the UC2017 files are here (as scripts/run_pipeline.sh does).
base_synthetic() {
  "$VENV/bin/python" -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1])).get("synthetic") else 1)' \
    "$MODELS/sg/model.json" 2>/dev/null
}
if [ ! -f "$MODELS/deployed.json" ] || { [ "$MODELS" = models ] && base_synthetic; }; then
  echo "[demo] training the base models (gesture-hri train --out $MODELS)"
  # passive OpenMP waits: spinning threads slow torch training several-fold on a busy machine (see enroll_cmd.py)
  OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}" "$VENV/bin/gesture-hri" train --out "$MODELS"
fi

# The operator enrols first. Enrolment adapts the models to one person (the glove is standardised
# per user), so the operator is the breakfast scenario's first subject, who then performs the whole
# breakfast (OPERATOR_SCENARIO: breakfast.yaml with that subject alone), after the guided session.
OPERATOR="$("$VENV/bin/python" -c 'import sys, yaml
print(yaml.safe_load(open(sys.argv[1]))["subjects"][0])' params/scenarios/breakfast.yaml)"
ENROLLED="$MODELS-enrolled-$OPERATOR"
OPERATOR_SCENARIO="$ENROLLED-breakfast.yaml"
"$VENV/bin/python" - "$OPERATOR" "$OPERATOR_SCENARIO" <<'EOF'
import os, sys, yaml
from gesture_hri.online.offline import scenario_variant
subject, target = int(sys.argv[1]), sys.argv[2]
text = "# params/scenarios/breakfast.yaml performed by its operator alone (scripts/demo.sh)\n" + \
    yaml.safe_dump(scenario_variant("breakfast", subjects=[subject]), sort_keys=False)
with open(f"{target}.tmp", "w") as f:
    f.write(text)
os.replace(f"{target}.tmp", target)
EOF
echo "[demo] enrolling the operator (subject $OPERATOR of the breakfast scenario) into $ENROLLED"
scripts/enroll_operator.sh --models "$MODELS" --scenario "$OPERATOR_SCENARIO" --out "$ENROLLED" || exit 1
echo "[demo] running the breakfast scenario, performed by the operator, with the enrolled models $ENROLLED"

# The operator performs the breakfast task in a closed loop (params/tasks/breakfast.yaml: goals, and the
# task manager's speeds: each jog gesture moves the tool 3 cm / turns it 17 deg), watching the robot:
# it repeats a gesture that got no response, stops a wrong move, gives up on a goal after its limit.
exec scripts/run_pipeline.sh --operator breakfast --set "operator:subject:=$OPERATOR" --models "$ENROLLED" "$@"
