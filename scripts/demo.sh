#!/usr/bin/env bash
# The main job: set up if needed, train the models if none are present, then run the
# whole graph on the breakfast scenario (params/scenarios/breakfast.yaml) at real time.
# Leaves in the run directory (runs/<timestamp>/): final_scene.png (iiwa_sim's camera),
# trajectory.png (tool trajectory above the gesture timeline), summary.txt / summary.json,
# one log per node. Extra arguments go to scripts/run_pipeline.sh (e.g. --rate 2, --run-dir DIR).
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

echo "[demo] set-up"
scripts/setup.sh
source scripts/env.sh

if ! "$VENV/bin/python" -c "from gesture_hri.data.locate import find_data_dir; find_data_dir()" 2>/dev/null; then
  echo "[demo] the UC2017 static-gesture files are not on this machine (see README: Data);"
  echo "[demo] fetching the public release into the user cache (gesture-hri data fetch)"
  if ! "$VENV/bin/gesture-hri" data fetch; then
    echo "[demo] could not fetch UC2017: the demo needs its static hand shapes (no synthetic stand-in" >&2
    echo "[demo] for static gestures exists). Put SG24_dataset_euler.h5 in \$UC2017_DIR and run again." >&2
    exit 1
  fi
fi

if [ ! -f models/deployed.json ]; then
  echo "[demo] no trained models in models/: training them (gesture-hri train --out models)"
  "$VENV/bin/gesture-hri" train --out models
fi

# Each jog gesture moves the tool 3 cm / turns it 17 deg (see params/scenarios/breakfast.yaml).
exec scripts/run_pipeline.sh --scenario breakfast --models models \
  --set task_manager:linear_speed:=0.03 --set task_manager:angular_speed:=0.3 \
  --set task_manager:jog_hold_time:=1.0 "$@"
