#!/usr/bin/env bash
# Start the whole gesture_hri graph without a launch system: one process per node
# (params/pipeline.yaml: node -> parameter file), one log per node in the run
# directory. A replay (a bag, or a scenario composed into a bag first): both drivers
# start with the graph, load the bag and wait; once every expected topic is matched,
# the drivers' included, they get one common start time. Or wait for live input.
# Prints the run summary at the end (docs/pipeline.md).
#
#   scripts/run_pipeline.sh [--scenario NAME|FILE | --bag BAG | --operator TASK | --live] [options]
#
#   --scenario S     compose scenario S (name in params/scenarios/ or a file; default: default)
#   --bag BAG        replay a rosbag2 bag holding /glove/raw and /tracker/pose
#   --operator TASK  the simulated operator (gesture-hri run operator) performs TASK (params/tasks/ name or
#                    file) in a closed loop, live, in place of the drivers; the run ends when it is done
#   --perfect        with --operator: perfect recognition (the operator publishes the decisions; the
#                    recognition nodes are not started)
#   --seed N         with --operator: the operator's seed (default 0)
#   --max-duration S with --operator: stop after S seconds even if the task is not done (default 900)
#   --live           no replay: wait for live sensor input until Ctrl-C
#   --data DIR       UC2017 data directory for composing and training (default: data discovery;
#                    without UC2017 static files on the machine: SYNTHETIC static gestures)
#   --rate F         replay speed factor (default 1 = real time)
#   --models DIR     trained models (default models/, or models-synthetic/ on SYNTHETIC data;
#                    trained there if missing)
#   --run-dir DIR    where logs, bags and the summary go (default runs/<timestamp>)
#   --pipeline FILE  node list (default params/pipeline.yaml)
#   --composed       run each group of the pipeline file in one process (gesture-hri run-group)
#   --set N:P:=V     extra parameter P of node N (repeatable), e.g. --set task_manager:jog_hold_time:=2.0
#   --record         also record /glove/raw /tracker/pose /ground_truth to <run-dir>/recorded
#   --start-delay S  seconds between the graph being up and the first frame (default 1; with
#                    --operator 5: the operator starts once the graph is up)
#   --ready-timeout S  give up if the graph is not up after S seconds (default 90)
#   --no-image       do not save the final scene image (nor, with --operator, the pictures and video)
#   --no-video       with --operator: no run video (run.mp4), only final_scene_hd.png and task_timeline.png
#   --check-args     only check the arguments (exit 0, or 2 with the error), start nothing
#
# Exit status: 0 done, 1 a node died (its name and log tail are printed), 2 bad
# arguments, 3 the graph did not come up, 130 / 143 interrupted (Ctrl-C / TERM).
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
die() { echo "run_pipeline: $*" >&2; exit 2; }

MODE=scenario SCENARIO=default BAG="" DATA="" RATE=1 MODELS="" RUN_DIR="" PIPELINE="" RECORD=0
TASK="" PERFECT=0 SEED=0 MAX_DURATION=900
START_DELAY="" READY_TIMEOUT=90 NO_IMAGE=0 NO_VIDEO=0 STOP_TIMEOUT=5 CHECK_ARGS=0 COMPOSED=()
SETS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) MODE=scenario SCENARIO="${2:?--scenario needs a value}"; shift 2 ;;
    --bag) MODE=bag BAG="${2:?--bag needs a value}"; shift 2 ;;
    --live) MODE=live; shift ;;
    --operator) MODE=operator TASK="${2:?--operator needs a task}"; shift 2 ;;
    --perfect) PERFECT=1; shift ;;
    --seed) SEED="${2:?--seed needs a value}"; shift 2 ;;
    --max-duration) MAX_DURATION="${2:?--max-duration needs a value}"; shift 2 ;;
    --data) DATA="${2:?--data needs a value}"; shift 2 ;;
    --rate) RATE="${2:?--rate needs a value}"; shift 2 ;;
    --models) MODELS="${2:?--models needs a value}"; shift 2 ;;
    --run-dir) RUN_DIR="${2:?--run-dir needs a value}"; shift 2 ;;
    --pipeline) PIPELINE="${2:?--pipeline needs a value}"; shift 2 ;;
    --set) SETS+=(--set "${2:?--set needs NODE:NAME:=VALUE}"); shift 2 ;;
    --record) RECORD=1; shift ;;
    --composed) COMPOSED=(--composed); shift ;;
    --start-delay) START_DELAY="${2:?}"; shift 2 ;;
    --ready-timeout) READY_TIMEOUT="${2:?}"; shift 2 ;;
    --no-image) NO_IMAGE=1; shift ;;
    --no-video) NO_VIDEO=1; shift ;;
    --check-args) CHECK_ARGS=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
# number OPTION VALUE OP BOUND: VALUE is a plain decimal number (no sign, exponent, inf or nan) with VALUE OP BOUND.
number() {
  [[ "$2" =~ ^[0-9]*\.?[0-9]+$ ]] || die "$1 $2: expected a number $3 $4"
  awk -v v="$2" -v b="$4" "BEGIN { exit !(v $3 b) }" || die "$1 $2: must be $3 $4"
}
[ "$MODE" != bag ] || [ -e "$BAG" ] || die "--bag $BAG: no such bag"
number --rate "$RATE" ">" 0
[[ "$SEED" =~ ^[0-9]+$ ]] || die "--seed $SEED: expected an integer >= 0"
number --max-duration "$MAX_DURATION" ">" 0
[ "$PERFECT" = 0 ] || [ "$MODE" = operator ] || die "--perfect needs --operator"
if [ "$MODE" = operator ]; then
  awk -v r="$RATE" 'BEGIN { exit !(r == 1) }' || die "--rate $RATE: the operator runs at real time only"
  [ -f "$TASK" ] || [ -f "params/tasks/${TASK%.yaml}.yaml" ] || die "--operator $TASK: no such task file (params/tasks/)"
fi
[ -n "$START_DELAY" ] || { [ "$MODE" = operator ] && START_DELAY=5 || START_DELAY=1; }
number --start-delay "$START_DELAY" ">=" 0
number --ready-timeout "$READY_TIMEOUT" ">" 0
[[ "$RATE" == *.* ]] || RATE="$RATE.0"   # the drivers' rate parameter is a double
[ "$CHECK_ARGS" = 0 ] || exit 0

if [ ! -x "$VENV/bin/python" ]; then
  echo "[pipeline] no .venv: running scripts/setup.sh"
  "$GESTURE_HRI_ROOT/scripts/setup.sh"
  source "$GESTURE_HRI_ROOT/scripts/env.sh"
fi
GH="$VENV/bin/gesture-hri"
PY="$VENV/bin/python"

# Which static gestures: UC2017 (models/) or, without the files, SYNTHETIC (models-synthetic/).
DATA_MODELS=""
if [ "$MODE" = scenario ] || [ -z "$MODELS" ]; then
  DATA_MODELS="$("$PY" -c 'import sys
from gesture_hri.data.locate import DataNotFoundError
from gesture_hri.data.sources import default_models_dir
try:
    print(default_models_dir(sys.argv[1] or None))
except DataNotFoundError as exc:
    sys.exit(f"run_pipeline: {exc}")' "$DATA")" || exit 2
  if [ "$DATA_MODELS" = models-synthetic ]; then
    echo "[pipeline] UC2017 static files not found on this machine: composing and training on SYNTHETIC"
    echo "[pipeline] static gestures (gesture_hri.data.synthetic_static); models default to models-synthetic/"
  fi
  MODELS="${MODELS:-$DATA_MODELS}"
fi

if [ -z "$RUN_DIR" ]; then
  RUN_DIR="runs/$(date +%Y%m%d-%H%M%S)"
  [ ! -e "$RUN_DIR" ] || RUN_DIR="$RUN_DIR-$$"
fi
mkdir -p "$RUN_DIR/logs"
RUN_DIR="$(cd "$RUN_DIR" && pwd)"
rm -f "$RUN_DIR/ready.json" "$RUN_DIR/failure.txt"
echo "[pipeline] run directory $RUN_DIR (ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, discovery $ROS_AUTOMATIC_DISCOVERY_RANGE)"

PIPELINE_ARGS=()
[ -z "$PIPELINE" ] || PIPELINE_ARGS=(--pipeline "$PIPELINE")
[ "$PERFECT" = 0 ] || PIPELINE_ARGS+=(--perfect)
TASK_ARGS=()
[ "$MODE" != operator ] || TASK_ARGS=(--task "$TASK")
NODE_LINES="$("$GH" pipeline nodes "${PIPELINE_ARGS[@]}" "${TASK_ARGS[@]}" "${COMPOSED[@]}" --models "$MODELS" "${SETS[@]}")" || exit 2
INPUT_KIND=--drivers
[ "$MODE" != operator ] || INPUT_KIND=--operator
DRIVER_LINES="$("$GH" pipeline nodes "${PIPELINE_ARGS[@]}" --models "$MODELS" $INPUT_KIND "${SETS[@]}")" || exit 2

# 0 when the SG model in $MODELS was trained on SYNTHETIC static data (its model.json says so).
models_synthetic() {
  "$PY" -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1])).get("synthetic") else 1)' \
    "$MODELS/sg/model.json" 2>/dev/null
}
if grep -q "models_dir:=" <<<"$NODE_LINES"; then
  RETRAIN=0
  if [ ! -f "$MODELS/deployed.json" ]; then
    echo "[pipeline] no trained models in $MODELS: training them (gesture-hri train --out $MODELS)"
    RETRAIN=1
  elif [ "$DATA_MODELS" = models ] && models_synthetic; then
    echo "[pipeline] the models in $MODELS were trained on SYNTHETIC static gestures but the UC2017 files are here" >&2
    if [ "$(basename "$MODELS")" != models-synthetic ]; then
      echo "[pipeline] retraining them on the real data (gesture-hri train --out $MODELS)" >&2
      RETRAIN=1
    fi
  elif [ "$DATA_MODELS" = models-synthetic ] && ! models_synthetic; then
    echo "[pipeline] note: the models in $MODELS were trained on UC2017 data; the stream is SYNTHETIC" >&2
  fi
  [ "$RETRAIN" = 0 ] || "$GH" train --out "$MODELS" ${DATA:+--data "$DATA"}
fi

if [ "$MODE" = scenario ]; then
  BAG="$RUN_DIR/stream"
  echo "[pipeline] composing scenario $SCENARIO into $BAG"
  "$GH" compose --scenario "$SCENARIO" ${DATA:+--data "$DATA"} --out "$BAG" --overwrite > "$RUN_DIR/logs/compose.log" 2>&1 \
    || { tail -20 "$RUN_DIR/logs/compose.log" >&2; echo "run_pipeline: composing $SCENARIO failed" >&2; exit 2; }
  sed 's/^/  /' "$RUN_DIR/logs/compose.log"
fi

declare -A PID=()      # name -> pid of every process this script started
declare -A GROUP_OF=() # group name -> its nodes (--composed)
NAMES=()               # graph nodes and drivers, in start order
DRIVERS=()
INTERRUPTED=""
on_signal() { INTERRUPTED="$1"; }
trap 'on_signal INT' INT
trap 'on_signal TERM' TERM

# setsid: the children are not in the terminal's process group, so Ctrl-C reaches
# only this script, which then stops them in order (monitor first: final image).
# GESTURE_HRI_PARENT_PID: each child watches this script and shuts down when it is
# gone, however it died (gesture_hri/ros/parent_watch.py), so no node is orphaned.
SETSID=""
command -v setsid >/dev/null 2>&1 && SETSID=setsid

# GESTURE_HRI_HOST_EXEC (scripts/run_hosts.sh): a command every process is started through, given its name
# first, that puts it on its host (scripts/in_host.sh: the host's network namespace).
HOST_EXEC=()
[ -z "${GESTURE_HRI_HOST_EXEC:-}" ] || HOST_EXEC=("$GESTURE_HRI_HOST_EXEC")
start() {  # start NAME LOG CMD...
  local name="$1" log="$2"; shift 2
  GESTURE_HRI_PARENT_PID=$$ $SETSID ${HOST_EXEC[@]+"${HOST_EXEC[@]}" "$name"} "$@" > "$log" 2>&1 < /dev/null &
  PID[$name]=$!
}

alive() { kill -0 "${PID[$1]}" 2>/dev/null; }
start_recorder() {
  start recorder "$RUN_DIR/logs/recorder.log" "$GH" bag record /glove/raw /tracker/pose /ground_truth \
    -o "$RUN_DIR/recorded" --overwrite
}

stop_all() {
  local name deadline
  for name in "${!PID[@]}"; do alive "$name" && kill -INT "${PID[$name]}" 2>/dev/null || true; done
  deadline=$((SECONDS + STOP_TIMEOUT))
  while [ $SECONDS -lt $deadline ]; do
    local any=""
    for name in "${!PID[@]}"; do alive "$name" && any=1; done
    [ -n "$any" ] || break
    sleep 0.1
  done
  for name in "${!PID[@]}"; do
    if alive "$name"; then
      echo "[pipeline] $name did not stop within $STOP_TIMEOUT s of SIGINT: killing it" >&2
      kill -KILL "${PID[$name]}" 2>/dev/null || true
    fi
    wait "${PID[$name]}" 2>/dev/null || true
  done
  PID=()
}
trap stop_all EXIT

stop_monitor() {  # TERM the monitor and let it write the summary
  [ -n "${PID[monitor]:-}" ] || return 0
  if alive monitor; then
    kill -TERM "${PID[monitor]}" 2>/dev/null || true
    local deadline=$((SECONDS + 30))
    while alive monitor && [ $SECONDS -lt $deadline ]; do sleep 0.1; done
  fi
}

print_summary() {
  [ -f "$RUN_DIR/summary.txt" ] && { echo; cat "$RUN_DIR/summary.txt"; echo "[pipeline] outputs in $RUN_DIR"; }
  local picture
  for picture in final_scene_hd.png task_timeline.png run.mp4 run.gif; do
    [ ! -f "$RUN_DIR/$picture" ] || echo "[pipeline] $picture: $RUN_DIR/$picture ($(du -h "$RUN_DIR/$picture" | cut -f1))"
  done
  return 0
}

# A node that exits is a failure, except a driver that finished its replay (status 0).
# Sets DEAD="NAME STATUS" and returns 0 when one died.
FINISHED=" "
check_nodes() {
  local name rc
  for name in "${NAMES[@]}"; do
    [[ "$FINISHED" == *" $name "* ]] && continue
    alive "$name" && continue
    rc=0; wait "${PID[$name]}" || rc=$?
    if [[ " ${DRIVERS[*]} " == *" $name "* ]] && [ "$rc" -eq 0 ]; then
      FINISHED+="$name "; continue
    fi
    DEAD="$name $rc"
    return 0
  done
  return 1
}

report_failure() {  # report_failure NAME RC
  local name="$1" rc="$2" log="$RUN_DIR/logs/$1.log" node="$1" group=""
  if [ -n "${GROUP_OF[$name]:-}" ]; then  # a group: the node it names as failed (gesture_hri/ros/node_main.py)
    group=" (in group '$name': ${GROUP_OF[$name]})"
    node="$(sed -n "s/^run-group $name: node '\(.*\)' failed$/\1/p" "$log" | tail -n 1)"
    node="${node:-$name}"
  fi
  {
    echo "run_pipeline: node '$node'$group died (exit status $rc); last lines of $log:"
    tail -n 25 "$log" | sed 's/^/  | /'
  } >&2
  echo "node $node$group died (exit status $rc)" > "$RUN_DIR/failure.txt"
  stop_monitor  # it records until the robot, halting on stale commands by itself, is still (or 5 s)
  print_summary
  echo "run_pipeline: FAILED: node '$node'$group died" >&2
  exit 1
}

while IFS=$'\t' read -r -a fields; do
  [ ${#fields[@]} -gt 0 ] || continue
  name="${fields[0]}"
  start "$name" "$RUN_DIR/logs/$name.log" "${fields[@]:1}"
  NAMES+=("$name")
  if [ "${fields[2]}" = run-group ]; then  # gesture-hri run-group --name NAME [--intra-process] NODE... --ros-args ...
    members=""
    for field in "${fields[@]:5}"; do
      case "$field" in --ros-args) break ;; --*) ;; *) members+="${members:+ }$field" ;; esac
    done
    GROUP_OF[$name]="$members"
  fi
done <<<"$NODE_LINES"
echo "[pipeline] started ${#NAMES[@]} nodes: ${NAMES[*]}"
if [ "$MODE" = scenario ] || [ "$MODE" = bag ]; then  # armed: they load the bag and wait for the start time
  while IFS=$'\t' read -r -a fields; do
    [ ${#fields[@]} -gt 0 ] || continue
    name="${fields[0]}"
    start "$name" "$RUN_DIR/logs/$name.log" "${fields[@]:1}" -p "bag:=$BAG" -p "rate:=$RATE" \
      -p wait_for_start:=true -p exit_when_done:=true
    NAMES+=("$name"); DRIVERS+=("$name")
  done <<<"$DRIVER_LINES"
  echo "[pipeline] started the drivers (${DRIVERS[*]}): they wait for the start time"
  [ "$RECORD" = 0 ] || start_recorder  # the monitor waits for its subscriptions too
fi

MONITOR=("$GH" pipeline monitor "${PIPELINE_ARGS[@]}" --run-dir "$RUN_DIR" --rate "$RATE"
         --ready-timeout "$READY_TIMEOUT" --start-delay "$START_DELAY")
case "$MODE" in
  live) MONITOR+=(--live) ;;
  operator) MONITOR+=(--operator "$TASK" --max-duration "$MAX_DURATION") ;;
  *) MONITOR+=(--bag "$BAG" --start-drivers)
     [ "$RECORD" = 0 ] || MONITOR+=(--recorder gesture_hri_bag_record) ;;
esac
[ "$NO_IMAGE" = 1 ] && MONITOR+=(--no-image)
[ "$NO_VIDEO" = 1 ] && MONITOR+=(--no-video)
start monitor "$RUN_DIR/logs/monitor.log" "${MONITOR[@]}"

until [ -f "$RUN_DIR/ready.json" ]; do
  [ -z "$INTERRUPTED" ] || { echo "[pipeline] interrupted ($INTERRUPTED) before the graph was up"; exit 130; }
  if check_nodes; then report_failure $DEAD; fi
  if ! alive monitor; then
    rc=0; wait "${PID[monitor]}" || rc=$?
    tail -n 5 "$RUN_DIR/logs/monitor.log" >&2
    echo "run_pipeline: the graph did not come up (monitor exit status $rc)" >&2
    exit 3
  fi
  sleep 0.2
done
START_AT="$("$VENV/bin/python" -c 'import json,sys; print(json.load(open(sys.argv[1]))["start_at"])' "$RUN_DIR/ready.json")"
echo "[pipeline] graph up"

if [ "$RECORD" = 1 ] && [ -z "${PID[recorder]:-}" ]; then start_recorder; fi  # live / operator: from now on

if [ "$MODE" = operator ]; then
  while IFS=$'\t' read -r -a fields; do
    [ ${#fields[@]} -gt 0 ] || continue
    name="${fields[0]}"
    start "$name" "$RUN_DIR/logs/$name.log" "${fields[@]:1}" -p "task:=$TASK" -p "seed:=$SEED" \
      -p "perfect:=$([ "$PERFECT" = 1 ] && echo true || echo false)" ${DATA:+-p "data_dir:=$DATA"} \
      -p "start_at:=$START_AT" -p exit_when_done:=true
    NAMES+=("$name"); DRIVERS+=("$name")
  done <<<"$DRIVER_LINES"
  echo "[pipeline] the operator performs task $TASK (seed $SEED, $([ "$PERFECT" = 1 ] && echo perfect || echo real) recognition)"
elif [ "$MODE" != live ]; then
  echo "[pipeline] replaying $BAG at rate $RATE from $START_AT (drivers: ${DRIVERS[*]})"
else
  echo "[pipeline] live: waiting for sensor input on /glove/raw and /tracker/pose (Ctrl-C to stop)"
fi

while alive monitor; do
  if [ -n "$INTERRUPTED" ]; then
    echo "[pipeline] interrupted ($INTERRUPTED): shutting down"
    stop_monitor
    print_summary
    [ "$INTERRUPTED" = INT ] && exit 130 || exit 143
  fi
  if check_nodes; then report_failure $DEAD; fi
  sleep 0.2
done
rc=0; wait "${PID[monitor]}" || rc=$?
unset "PID[monitor]"
print_summary
[ "$rc" -eq 0 ] || { echo "run_pipeline: monitor failed (exit status $rc), see $RUN_DIR/logs/monitor.log" >&2; exit 1; }
echo "[pipeline] done"
