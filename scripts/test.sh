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

# The core alone (spline, architecture, mechanics, model; no adapter feature): it must build
# and pass its unit tests with no ROS/DDS, iceoryx2, MCAP, plotting, async or CLI dependency
# (src/lib.rs, "The flow"). `cargo test --lib` builds the core's library code itself; the
# dependency check reads the resolved graph. Cost on a fresh clone: the core's dependencies
# (nalgebra, faer, serde, ...) are compiled once more, with the core's smaller feature set
# (about 4 CPU-minutes, 2 minutes on 2 cores; the default build's artefacts cannot be reused
# because Cargo unifies dependency features per build).
log "core alone: no adapter dependency, builds, unit tests pass (--no-default-features)"
core_deps="$(cargo tree --no-default-features --edges normal --prefix none)"
if grep -E '^(ros2-client|rustdds|iceoryx2|mcap|plotters|smol|signal-hook|async-channel|clap|serde_json|cdr-encoding|roxmltree) ' <<<"$core_deps"; then
  echo "the core depends on an adapter crate (listed above)" >&2
  exit 1
fi
cargo test --release --no-default-features --lib

log "error messages do not print their own source (scripts/check-error-sources.py)"
python3 scripts/check-error-sources.py
log "every public type has an # Examples doctest (scripts/check-examples.py)"
python3 scripts/check-examples.py

log "build once (release, all targets and tests)"
cargo build --release --all-targets
cargo test --release --no-run

# CI gates: lints on every target, and the docs (every public item documented, no broken
# intra-doc links). Same profile and target dir as the build: clippy re-checks only the
# crate's own targets on top of the dependencies' metadata.
log "clippy (all targets, warnings are errors)"
cargo clippy --release --all-targets -- -D warnings
log "docs (missing docs and broken intra-doc links are errors)"
RUSTDOCFLAGS="-D missing_docs -D rustdoc::broken_intra_doc_links" cargo doc --release --no-deps

if [ -z "${SKIP_PYTHON:-}" ]; then
  log "colcon build of the interface package"
  scripts/build-interfaces.sh
fi

# a per-run iceoryx2 prefix; tests clean their own files, this catches leftovers
export MYOLATTICE_TEST_RUN="run$$"
# A test whose peer (Python venv module, network namespace, mount namespace) is missing
# FAILS here instead of skipping (tests/support/require.rs, tests/python/conftest.py).
# Without the Python venv (SKIP_PYTHON=1) the Rust tests that need it skip, saying so.
if [ -z "${SKIP_PYTHON:-}" ]; then
  export MYOLATTICE_REQUIRE_PEERS="${MYOLATTICE_REQUIRE_PEERS:-1}"
fi
status=0
log "rust tests (inside the isolated network namespace)"
scripts/netns-run cargo test --release --offline -- --test-threads 2 || status=$?

if [ -z "${SKIP_PYTHON:-}" ]; then
  log "python tests (inside the isolated network namespace)"
  scripts/netns-run "$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider tests/python || status=$?
fi
exit $status
