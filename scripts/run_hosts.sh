#!/usr/bin/env bash
# Run the gesture_hri graph across three hosts on this machine: Linux network namespaces on a private test
# subnet (10.213.7.0/24), each with one veth link to a bridge in a fourth namespace (the LAN switch):
#   sensor host       glove_driver, tracker_driver (and the recorder of --record)
#   recognition host  fusion, segmentation, sg_classifier, dg_classifier, decision
#   robot host        task_manager, iiwa_sim, and the run monitor (what the robot did is recorded where it
#                     happened, complete when the robot's link fails)
# DDS discovers over that subnet only (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and UDP transport inside the
# namespaces; nothing runs in the machine's own namespace). Takes run_pipeline.sh's options and leaves the
# same outputs (docs/pipeline.md); the hosts and links are removed on exit, Ctrl-C, TERM or failure.
#
#   scripts/run_hosts.sh [run_pipeline.sh options]   e.g. --scenario short --rate 2 --run-dir runs/hosts
#
# Faults while it runs (another shell; TAG is printed at the start, ghri<pid of this script>):
#   .venv/bin/python -m gesture_hri.netns --tag TAG fault robot down|up
#   .venv/bin/python -m gesture_hri.netns --tag TAG fault sensor throttle --rate-kbit 200 --queue-bytes 8192
#
# Needs root (network namespaces): without it, or when the hosts cannot be built, says so and exits 4 having
# left nothing behind. Otherwise the
# exit status of run_pipeline.sh (0 done, 1 a node died, 2 bad arguments, 3 graph not up, 130 / 143
# interrupted). Details: docs/deployment.md.
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

case "${1:-}" in -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;; esac
"$GESTURE_HRI_ROOT/scripts/run_pipeline.sh" --check-args "$@" || exit $?
[[ " $* " != *" --check-args "* ]] || exit 0
if [ "$(id -u)" != 0 ]; then  # before any set-up: nothing is changed without root
  echo "run_hosts: network namespaces need root (CAP_NET_ADMIN); run as root: not started" >&2
  exit 4
fi
[ -x "$VENV/bin/python" ] || "$GESTURE_HRI_ROOT/scripts/setup.sh"
PY="$VENV/bin/python"
NETNS=("$PY" -m gesture_hri.netns --tag "ghri$$")
if ! reason="$("${NETNS[@]}" check)"; then
  echo "run_hosts: $reason: not started" >&2
  exit 4
fi

CHILD=""
INTERRUPTED=""
cleanup() {
  trap - EXIT INT TERM
  if [ -n "$CHILD" ] && kill -0 "$CHILD" 2>/dev/null; then
    kill -TERM "$CHILD" 2>/dev/null || true
    wait "$CHILD" 2>/dev/null || true
  fi
  "${NETNS[@]}" cleanup || true
}
trap cleanup EXIT
# A background job of a script ignores SIGINT (bash), so Ctrl-C is passed on as TERM: run_pipeline.sh stops the
# graph, we wait for it and exit 130. TERM is passed on as it is.
# Before run_pipeline.sh is started a signal ends the set-up at once (the EXIT trap removes the hosts).
trap 'INTERRUPTED=130; if [ -n "$CHILD" ]; then kill -TERM "$CHILD" 2>/dev/null || true; else exit 130; fi' INT
trap 'if [ -n "$CHILD" ]; then kill -TERM "$CHILD" 2>/dev/null || true; else exit 143; fi' TERM

HOSTS="$("${NETNS[@]}" setup)" || { echo "run_hosts: could not build the hosts (see above): not started" >&2; exit 4; }
echo "[hosts] building hosts ghri$$: $HOSTS (inside them: DDS discovery SUBNET, UDP only)"
PIPELINE_FILE=""  # run_pipeline.sh's --pipeline, whose groups (--composed) need a host too
for ((i = 1; i < $#; i++)); do [ "${!i}" != --pipeline ] || { j=$((i + 1)); PIPELINE_FILE="${!j}"; }; done
MAP="$("${NETNS[@]}" map ${PIPELINE_FILE:+--pipeline "$PIPELINE_FILE"})" || {
  echo "run_hosts: could not place the graph's processes on the hosts (see above): not started" >&2; exit 4; }
{ read -r HOST_MAP; read -r HOST_ENV; } <<<"$MAP"
export GESTURE_HRI_HOST_MAP="$HOST_MAP" GESTURE_HRI_HOST_ENV="$HOST_ENV"
export GESTURE_HRI_HOST_EXEC="$GESTURE_HRI_ROOT/scripts/in_host.sh"

# If this script is killed outright (SIGKILL: no trap runs), run_pipeline.sh gets TERM and stops the graph; the
# namespaces are then left for the next run to remove (those of dead runs: gesture_hri.netns.stale_tags).
PDEATH=()
setpriv --help 2>/dev/null | grep -q pdeathsig && PDEATH=(setpriv --pdeathsig TERM)
${PDEATH[@]+"${PDEATH[@]}"} "$GESTURE_HRI_ROOT/scripts/run_pipeline.sh" "$@" &
CHILD=$!
while :; do  # a trapped signal ends the wait early (status > 128): wait again while the child runs
  rc=0; wait "$CHILD" || rc=$?
  [ "$rc" -gt 128 ] && kill -0 "$CHILD" 2>/dev/null && continue
  break
done
CHILD=""
exit "${INTERRUPTED:-$rc}"
