#!/usr/bin/env bash
# build-interfaces.sh: colcon-build the repo's ament_cmake package `myolattice`
# (interface types from msg/ and srv/, plus the node executable if
# target/release/myolattice exists) into build/ros_ws/{build,install,log},
# using the Jazzy prefix in .venv (scripts/setup-venv.sh).
#
# Afterwards: `. build/ros_ws/install/setup.sh` (or set AMENT_PREFIX_PATH,
# PYTHONPATH, LD_LIBRARY_PATH as tests/python/conftest.py does) and rclpy imports
# `from myolattice.msg import MuscleState`.
# Usage: scripts/build-interfaces.sh [extra colcon build args]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
WS="$ROOT/build/ros_ws"
if [ ! -x "$VENV/bin/colcon" ]; then
  echo "build-interfaces: $VENV/bin/colcon missing; run scripts/setup-venv.sh first" >&2
  exit 2
fi
export VIRTUAL_ENV="$VENV"
export PATH="$VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VENV"
export CMAKE_PREFIX_PATH="$VENV"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PYTHONNOUSERSITE=1
# Stage the package's own files into build/ros_ws/src/myolattice: building from the
# repo root directly fails when the venv lives inside it (CMake refuses include
# dirs such as .venv/.../numpy/_core/include that are "prefixed in the source
# directory"). Outside the test setup, `colcon build` in a workspace whose src/
# holds this repo works as usual.
PKG="$WS/src/myolattice"
rm -rf "$PKG"
mkdir -p "$PKG"
cp -a "$ROOT/package.xml" "$ROOT/CMakeLists.txt" "$ROOT/msg" "$ROOT/srv" "$PKG/"
for d in config launch; do
  if [ -d "$ROOT/$d" ]; then cp -a "$ROOT/$d" "$PKG/"; fi
done
BIN="${MYOLATTICE_BIN:-$ROOT/target/release/myolattice}"
cd "$WS"
exec "$VENV/bin/colcon" --log-base "$WS/log" build \
  --paths "$PKG" \
  --build-base "$WS/build" --install-base "$WS/install" \
  --event-handlers console_direct- \
  --cmake-force-configure \
  --cmake-args -DBUILD_TESTING=OFF -DMYOLATTICE_BINARY="$BIN" -DPython3_EXECUTABLE="$VENV/bin/python" \
  "$@"
