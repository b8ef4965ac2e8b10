#!/usr/bin/env bash
# fuzz.sh: build and run the libFuzzer targets in fuzz/ (cargo-fuzz layout).
#
# Usage:
#   scripts/fuzz.sh list                  list the targets
#   scripts/fuzz.sh smoke                 build all targets, run each over its seeds once (-runs=0)
#   scripts/fuzz.sh TARGET [SECONDS]      fuzz one target (default 60 s)
#   scripts/fuzz.sh all [SECONDS]         fuzz every target in turn (default 60 s each)
#
# Needs the nightly toolchain (rustup toolchain install nightly) and a C++ compiler
# (libfuzzer-sys builds libFuzzer). cargo-fuzz is not needed: this script passes
# cargo-fuzz's instrumentation flags to `cargo +nightly build` itself. (The layout
# is cargo-fuzz's, so `cargo +nightly fuzz run TARGET --fuzz-dir fuzz` works too.)
#
# Environment:
#   CARGO_TARGET_DIR   build directory (default /work/fuzz-target; never the main target/)
#   FUZZ_SANITIZER     address (default) or none
#   FUZZ_JOBS          parallel fuzzing jobs for one target (default 1)
#   FUZZ_ARGS          extra libFuzzer arguments (e.g. "-max_len=8192")
#
# Seeds (committed) are in fuzz/seeds/TARGET; inputs found while fuzzing go to
# fuzz/corpus/TARGET and crashes to fuzz/artifacts/TARGET/ (both git-ignored;
# copy a small interesting input into seeds/ to keep it). Reproduce a crash with
#   scripts/fuzz.sh TARGET 0 fuzz/artifacts/TARGET/crash-...   (runs just that input)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FUZZ="$ROOT/fuzz"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/work/fuzz-target}"
SANITIZER="${FUZZ_SANITIZER:-address}"
JOBS="${FUZZ_JOBS:-1}"
TRIPLE="$(rustc +nightly -vV | sed -n 's/^host: //p')"

targets() {
  sed -n 's/^name = "\(.*\)"$/\1/p' "$FUZZ/Cargo.toml" | grep -v '^myolattice-fuzz$'
}

build() {
  # Same instrumentation cargo-fuzz uses (sancov + optional ASan), debug assertions on.
  local flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4"
  flags+=" -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table"
  flags+=" -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
  if [[ "$SANITIZER" == address ]]; then
    flags+=" -Zsanitizer=address"
  fi
  (cd "$FUZZ" && RUSTFLAGS="$flags" cargo +nightly build --release --target "$TRIPLE" --bins "$@")
}

binary() {
  echo "$CARGO_TARGET_DIR/$TRIPLE/release/$1"
}

run_target() {
  local t="$1" secs="$2"
  shift 2
  mkdir -p "$FUZZ/corpus/$t" "$FUZZ/artifacts/$t"
  local args=(-artifact_prefix="$FUZZ/artifacts/$t/" -timeout=10 -rss_limit_mb=2048)
  # shellcheck disable=SC2206
  args+=(${FUZZ_ARGS:-})
  if [[ $# -gt 0 ]]; then
    "$(binary "$t")" "${args[@]}" "$@"
  elif [[ "$secs" == smoke ]]; then
    "$(binary "$t")" "${args[@]}" -runs=0 "$FUZZ/seeds/$t"
  else
    if [[ "$JOBS" -gt 1 ]]; then
      # libFuzzer writes one fuzz-N.log per job into the working directory
      args+=(-jobs="$JOBS" -workers="$JOBS")
      cd "$FUZZ/artifacts/$t"
    fi
    "$(binary "$t")" "${args[@]}" -max_total_time="$secs" "$FUZZ/corpus/$t" "$FUZZ/seeds/$t"
  fi
}

cmd="${1:-smoke}"
case "$cmd" in
  list)
    targets
    ;;
  smoke)
    build
    for t in $(targets); do
      echo "== $t (seed corpus)"
      run_target "$t" smoke
    done
    ;;
  all)
    secs="${2:-60}"
    build
    for t in $(targets); do
      echo "== $t ($secs s)"
      run_target "$t" "$secs"
    done
    ;;
  *)
    if ! targets | grep -qx "$cmd"; then
      echo "unknown target '$cmd'; targets: $(targets | tr '\n' ' ')" >&2
      exit 2
    fi
    secs="${2:-60}"
    shift $(($# < 2 ? $# : 2))
    build --bin "$cmd"
    run_target "$cmd" "$secs" "$@"
    ;;
esac
