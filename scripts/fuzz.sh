#!/usr/bin/env bash
# fuzz.sh: build and run the libFuzzer targets in fuzz/ (cargo-fuzz layout).
#
# Usage:
#   scripts/fuzz.sh list                  list the targets
#   scripts/fuzz.sh smoke                 build all targets, run each over its seeds once (-runs=0)
#   scripts/fuzz.sh TARGET [SECONDS]      fuzz one target (default 60 s)
#   scripts/fuzz.sh all [SECONDS]         fuzz every target in turn (default 60 s each)
#   scripts/fuzz.sh million [TARGET...]   run each target (default: all) for 10^6 executions,
#                                         one after the other, and print per target the
#                                         executions, wall time, exec/s, corpus size, slowest
#                                         input, peak RSS and crashes (timeouts, OOMs count
#                                         too; table also in fuzz/artifacts/million.md);
#                                         inputs up to 4096 bytes (larger seeds, such as the
#                                         10 KB soleus models, are truncated while fuzzing;
#                                         the corpus replay test runs them whole)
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
#   FUZZ_RUNS          executions per target for `million` (default 1000000)
#
# The checks the targets run live in fuzz/checks.rs; tests/fuzz_corpus.rs replays
# fuzz/seeds/ and fuzz/regressions/ through them on stable (`cargo test`), which is
# what CI runs. Put a minimized crash into fuzz/regressions/TARGET/ once it is fixed.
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

# One target for FUZZ_RUNS executions; appends a row to $SUMMARY. Never stops the loop.
million_target() {
  local t="$1" runs="${FUZZ_RUNS:-1000000}"
  local log="$FUZZ/artifacts/$t/million.log"
  mkdir -p "$FUZZ/corpus/$t" "$FUZZ/artifacts/$t"
  local before after start end rc=0
  before="$(find "$FUZZ/artifacts/$t" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' -o -name 'slow-unit-*' \) | wc -l)"
  start="$(date +%s.%N)"
  # shellcheck disable=SC2206
  local extra=(${FUZZ_ARGS:-})
  "$(binary "$t")" -artifact_prefix="$FUZZ/artifacts/$t/" -timeout=10 -rss_limit_mb=2048 \
    -runs="$runs" -max_len=4096 -print_final_stats=1 "${extra[@]}" "$FUZZ/corpus/$t" "$FUZZ/seeds/$t" \
    >"$log" 2>&1 || rc=$?
  end="$(date +%s.%N)"
  after="$(find "$FUZZ/artifacts/$t" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' -o -name 'slow-unit-*' \) | wc -l)"
  local execs corpus secs rate found slowest rss
  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  slowest="$(sed -n 's/^stat::slowest_unit_time_sec: *//p' "$log" | tail -1)"
  rss="$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)"
  execs="${execs:-$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#')}"
  # corpus entries libFuzzer holds at the end (seeds + what it kept), else the directory's files
  corpus="$(grep -o 'corp: [0-9]*' "$log" | tail -1 | sed 's/corp: //')"
  corpus="${corpus:-$(find "$FUZZ/corpus/$t" -type f | wc -l)}"
  secs="$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')"
  rate="$(awk -v n="${execs:-0}" -v s="$secs" 'BEGIN { printf "%.0f", (s > 0 ? n / s : 0) }')"
  found=$((after - before))
  if [[ $rc -ne 0 && $found -eq 0 ]]; then found="exit $rc"; fi
  if [[ $rc -ne 0 || "$found" != 0 ]]; then FAILED=1; fi
  printf '| %s | %s | %s | %s | %s | %s | %s | %s |\n' "$t" "${execs:-?}" "$secs" "$rate" "$corpus" \
    "${slowest:-?}" "${rss:-?}" "$found" | tee -a "$SUMMARY"
  if [[ $rc -ne 0 ]]; then
    echo "   $t failed (exit $rc): see $log" >&2
    grep -m3 -E 'panicked|ERROR: libFuzzer|SUMMARY|Test unit written' "$log" >&2 || true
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
  million)
    shift
    if [[ $# -eq 0 ]]; then
      set -- $(targets)
    fi
    build
    mkdir -p "$FUZZ/artifacts"
    SUMMARY="$FUZZ/artifacts/million.md"
    {
      echo "runs per target: ${FUZZ_RUNS:-1000000}; $(date -u +%Y-%m-%dT%H:%MZ); sanitizer $SANITIZER; $(nproc) cores"
      echo
      echo "| target | executions | seconds | exec/s | corpus entries | slowest input (s) | peak RSS (MB) | crashes |"
      echo "|---|---:|---:|---:|---:|---:|---:|---:|"
    } | tee "$SUMMARY"
    FAILED=0
    for t in "$@"; do
      if ! targets | grep -qx "$t"; then
        echo "unknown target '$t'" >&2
        exit 2
      fi
      million_target "$t"
    done
    exit "$FAILED"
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
