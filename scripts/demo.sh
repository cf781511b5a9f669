#!/usr/bin/env bash
# The main job: set up if needed, train the models if none are present, then run the
# whole graph on the breakfast scenario (params/scenarios/breakfast.yaml) at real time.
# Without the UC2017 static files (and no network to fetch them) it says so and runs on
# SYNTHETIC static gestures, with its models in models-synthetic/ instead of models/.
# Leaves in the run directory (runs/<timestamp>/): final_scene.png (iiwa_sim's camera),
# trajectory.png (tool trajectory above the gesture timeline), summary.txt / summary.json,
# one log per node. Extra arguments go to scripts/run_pipeline.sh (e.g. --rate 2, --run-dir DIR).
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

# Bad arguments fail at once (exit 2), not after the set-up and the data fetch.
case " $* " in *" -h "*|*" --help "*) exec scripts/run_pipeline.sh --help ;; esac
scripts/run_pipeline.sh --scenario breakfast "$@" --check-args || exit 2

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

# scripts/run_pipeline.sh trains the models into $MODELS if there are none (or if they were
# trained on SYNTHETIC static data while the UC2017 files are here).
# Each jog gesture moves the tool 3 cm / turns it 17 deg (see params/scenarios/breakfast.yaml).
exec scripts/run_pipeline.sh --scenario breakfast --models "$MODELS" \
  --set task_manager:linear_speed:=0.03 --set task_manager:angular_speed:=0.3 \
  --set task_manager:jog_hold_time:=1.0 "$@"
