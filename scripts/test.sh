#!/usr/bin/env bash
# Sets up if needed, then runs the test suite. Extra arguments go to pytest.
set -euo pipefail
source "$(dirname "$0")/env.sh"
"$GESTURE_HRI_ROOT/scripts/setup.sh"
cd "$GESTURE_HRI_ROOT"
exec "$VENV/bin/python" -m pytest -q -p no:cacheprovider "$@"
