#!/usr/bin/env bash
# One-command set-up: creates .venv at the repository root, installs the pinned
# dependencies of requirements.txt, builds the interface package in msg_defs/
# into the venv and installs gesture_hri itself (editable). Idempotent: a second
# run with nothing changed takes seconds.
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$GESTURE_HRI_ROOT"

step() { echo "[setup] $*"; }
fail() { echo "[setup] FAILED at step: $CURRENT_STEP (see output above)" >&2; }
trap fail ERR

PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
STAMP="$VENV/.gesture_hri_setup"
fingerprint() {
  cat requirements.txt setup.py setup.cfg package.xml gesture_hri/nodes/__init__.py \
      $(find msg_defs -type f | sort) | sha256sum | cut -d' ' -f1
}
want="$(fingerprint)"
# Byte-compile the package (an editable install is not): every node process would otherwise compile the
# modules it imports again when PYTHONDONTWRITEBYTECODE is set; only what changed is rewritten.
compile_package() { "$VENV/bin/python" -m compileall -q gesture_hri >/dev/null || true; }
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] && "$VENV/bin/python" -c "import gesture_hri, gesture_hri_msgs" 2>/dev/null; then
  compile_package
  step "up to date ($VENV)"
  exit 0
fi

CURRENT_STEP="create virtual environment"
if [ ! -x "$VENV/bin/python" ]; then
  step "$CURRENT_STEP with $($PYTHON --version)"
  "$PYTHON" -m venv "$VENV"
fi

pip_install() {  # pip install ARGS... without pip's one-file-at-a-time byte-compilation (done on every core below)
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-compile "$@" \
    2> >(grep -v "is ignored: it is neither a file nor a directory" >&2)
}
CURRENT_STEP="install the pinned ROS 2 packages and numpy (requirements.txt), which the interface package builds with"
step "$CURRENT_STEP"
pip_install -r <(grep -E '^(ros-jazzy-[a-z0-9-]+|catkin-pkg|empy|lark|numpy)==' requirements.txt)

# The rest of requirements.txt (torch, scipy, ...) installs and byte-compiles while the interface
# package builds (each uses one core most of the time: set-up 203 -> 180 s on 2 cores).
CURRENT_STEP="install the other pinned Python dependencies (requirements.txt)"
step "$CURRENT_STEP (in the background)"
rest_log="$VENV/.setup_dependencies.log"
(
  pip_install -r requirements.txt
  "$VENV/bin/python" -m compileall -q -j 0 "$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" \
    >/dev/null 2>&1 || true  # a file that does not compile (test data of a package, warnings) is not ours to fix
) > "$rest_log" 2>&1 &
rest=$!
trap 'kill "$rest" 2>/dev/null || true' EXIT

CURRENT_STEP="build interface package msg_defs/gesture_hri_msgs (cmake + rosidl)"
step "$CURRENT_STEP"
build="$GESTURE_HRI_ROOT/build/gesture_hri_msgs"
rm -rf "$build"; mkdir -p "$build"
(
  cd "$build"
  AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" \
    cmake "$GESTURE_HRI_ROOT/msg_defs/gesture_hri_msgs" \
      -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$VENV/bin/python" \
      -DBUILD_TESTING=OFF > cmake.log 2>&1 || { tail -40 cmake.log; exit 1; }
  make -j"$(nproc)" > make.log 2>&1 || { tail -40 make.log; exit 1; }
  make install > install.log 2>&1 || { tail -40 install.log; exit 1; }
)

CURRENT_STEP="install the other pinned Python dependencies (requirements.txt)"
wait "$rest" || { cat "$rest_log" >&2; false; }
trap - EXIT
cat "$rest_log" >&2; rm -f "$rest_log"

CURRENT_STEP="install gesture_hri (editable)"
step "$CURRENT_STEP"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e . 2> >(grep -v "is ignored: it is neither a file nor a directory" >&2)

compile_package
CURRENT_STEP="check imports"
"$VENV/bin/python" -c "import rclpy, gesture_hri_msgs.msg, gesture_hri, torch, pinocchio, pybullet_data, rosbags" >/dev/null
echo "$want" > "$STAMP"
trap - ERR
step "done ($VENV)"
