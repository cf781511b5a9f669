#!/usr/bin/env bash
# Sets up if needed, then runs the test suite.
#
# With arguments: one pytest run, the arguments passed on (e.g. a file, -k, --durations=20).
# Without: two runs side by side. The tests that start ROS nodes (marker `ros`, timing-sensitive:
# real-time streams, DDS discovery) run at normal priority; the others (pure, CPU-bound, no
# timing) run beside them at idle priority (SCHED_IDLE: only on CPU time the graph tests leave
# unused), so the graph tests see the machine they would see alone and the suite takes about the
# time of the graph tests. GESTURE_HRI_TEST_SERIAL=1: one run of everything, in order.
set -euo pipefail
source "$(dirname "$0")/env.sh"
"$GESTURE_HRI_ROOT/scripts/setup.sh"
cd "$GESTURE_HRI_ROOT"
PYTEST=("$VENV/bin/python" -m pytest -q -p no:cacheprovider)
if [ $# -gt 0 ] || [ "${GESTURE_HRI_TEST_SERIAL:-0}" = 1 ]; then
  exec "${PYTEST[@]}" "$@"
fi

IDLE=(chrt --idle 0)
"${IDLE[@]}" true 2>/dev/null || IDLE=(nice -n 19)
log="$(mktemp "${TMPDIR:-/tmp}/gesture_hri_tests_without_ros.XXXXXX")"
# the idle run's tests get CPU only when the graph tests leave some: pytest-timeout's hang guard
# (300 s, setup.cfg) is widened for them, they have no timing to meet
"${IDLE[@]}" "${PYTEST[@]}" -m "not ros" -o timeout=1200 > "$log" 2>&1 &
offline=$!
trap 'kill "$offline" 2>/dev/null || true' INT TERM
echo "[test] tests without ROS nodes: running beside the graph tests at idle priority (${IDLE[*]}); their report follows"
echo "[test] tests with ROS nodes (-m ros):"
rc_ros=0
"${PYTEST[@]}" -m ros || rc_ros=$?
rc_offline=0
wait "$offline" || rc_offline=$?
trap - INT TERM
echo
echo "[test] tests without ROS nodes (-m 'not ros'):"
cat "$log"
rm -f "$log"
echo
echo "[test] with ROS nodes: exit status $rc_ros; without: exit status $rc_offline"
[ "$rc_ros" -eq 0 ] || exit "$rc_ros"
exit "$rc_offline"
