#!/usr/bin/env bash
# Soak of the ROS 2 node (issue 8, point 2): the bundled soleus at 1 kHz for SECONDS
# (default 600) with a Jazzy rclpy peer publishing activations at 100 Hz and reading
# every topic, and a shared-memory consumer; prints resident memory growth, per-topic
# counts and reliable-topic losses, real-time lag, skipped steps, NaN count and
# shared-memory frames/gaps. The body is tests/python/soak.py (test_soak.py runs it
# for 60 s in the suite). Everything that speaks DDS runs inside scripts/netns-run.
#
#   scripts/soak.sh            # 10 minutes
#   scripts/soak.sh 120        # 2 minutes
#   SOAK_JSON=out.json scripts/soak.sh   # also write the figures as JSON
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
SECONDS_ARG="${1:-600}"
case "$SECONDS_ARG" in
  ''|*[!0-9.]*) echo "usage: scripts/soak.sh [SECONDS]" >&2; exit 2 ;;
esac
[ -x .venv/bin/python ] || scripts/setup-venv.sh
[ -x "${MYOLATTICE_BIN:-target/release/myolattice}" ] || cargo build --release
extra=()
[ -n "${SOAK_JSON:-}" ] && extra+=(--json "$SOAK_JSON")
exec scripts/netns-run "$ROOT/.venv/bin/python" tests/python/soak.py --duration "$SECONDS_ARG" "${extra[@]}"
