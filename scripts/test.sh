#!/usr/bin/env bash
# The full test suite on a fresh machine: installs what it needs, builds once,
# then runs every Rust and Python test inside ONE isolated network namespace that
# holds only loopback (scripts/netns-run), so no DDS traffic reaches a real interface.
#
#   scripts/test.sh            # everything
#   SKIP_PYTHON=1 scripts/test.sh   # Rust tests only
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
log() { printf '\n== %s (%s)\n' "$*" "$(date +%T)"; }

log "system packages"
need=()
command -v ip >/dev/null 2>&1 || need+=(iproute2)
command -v unshare >/dev/null 2>&1 || need+=(util-linux)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi

if [ -z "${SKIP_PYTHON:-}" ]; then
  log "python venv with the third-party peers (scripts/setup-venv.sh)"
  scripts/setup-venv.sh
fi

log "build once (release, all targets and tests)"
cargo build --release --all-targets
cargo test --release --no-run

if [ -z "${SKIP_PYTHON:-}" ]; then
  log "colcon build of the interface package"
  scripts/build-interfaces.sh
fi

# a per-run iceoryx2 prefix; tests clean their own files, this catches leftovers
export MYOLATTICE_TEST_RUN="run$$"
status=0
log "rust tests (inside the isolated network namespace)"
scripts/netns-run cargo test --release --offline -- --test-threads 2 || status=$?

if [ -z "${SKIP_PYTHON:-}" ]; then
  log "python tests (inside the isolated network namespace)"
  scripts/netns-run "$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider tests/python || status=$?
fi
exit $status
