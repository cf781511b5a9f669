# Sourced by every gesture_hri script: the project's environment, DDS on loopback.
# Usage: source "$(dirname "$0")/env.sh"
GESTURE_HRI_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export GESTURE_HRI_ROOT
VENV="$GESTURE_HRI_ROOT/.venv"
export VENV
# DDS discovery stays on this machine unless the user has chosen otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
if [ -d "$VENV" ]; then
  export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export PATH="$VENV/bin:$PATH"
fi
