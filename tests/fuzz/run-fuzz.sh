#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, -DTERRAIN_FUZZ=ON) in a build directory of their own and
# runs each for a bounded time from its committed seed corpus (tests/fuzz/corpus/<target>).
#   tests/fuzz/run-fuzz.sh [BUILD_DIR] [SECONDS_PER_TARGET] [target ...]
# BUILD_DIR defaults to build-fuzz, SECONDS_PER_TARGET to 60; without targets all run.
# Prints one JSON line per target ({"target", "seconds", "executions", "exec_per_s",
# "corpus", "coverage", "findings", "status"}) and a table at the end. New inputs go to
# BUILD_DIR/fuzz-corpus/<target> (the committed corpus is only read); a crashing input is
# written to BUILD_DIR/fuzz-findings/<target>/. Exits 1 when any target found a crash, leak,
# timeout or out-of-memory, 2 on a build error.
# Environment: JOBS (build jobs, default 2), CC / CXX (default clang / clang++),
# FUZZ_MAX_LEN (bytes, default 65536), FUZZ_TIMEOUT (s per input, default 10),
# FUZZ_RSS_LIMIT_MB (default 2048).
set -euo pipefail
SOURCE_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUILD_DIR=${1:-build-fuzz}
SECONDS_PER_TARGET=${2:-60}
shift $(( $# > 2 ? 2 : $# ))
case "$BUILD_DIR" in /*) ;; *) BUILD_DIR="$SOURCE_DIR/$BUILD_DIR" ;; esac
JOBS=${JOBS:-2}
ALL_TARGETS=(tum_dataset_fuzzer trajectory_fuzzer image_fuzzer config_fuzzer mcap_fuzzer
             dds_sensor_fuzzer dds_blocks_fuzzer dds_grid_fuzzer dds_plan_fuzzer plan_request_fuzzer)
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL_TARGETS[@]}")

start=$(date +%s)
if [ "${FUZZ_NO_BUILD:-0}" = 1 ]; then
  echo "== [1/2] no build (FUZZ_NO_BUILD=1): targets of $BUILD_DIR/fuzz"
  for t in "${TARGETS[@]}"; do
    [ -x "$BUILD_DIR/fuzz/$t" ] || { echo "[fuzz] $BUILD_DIR/fuzz/$t not built" >&2; exit 2; }
  done
else
  echo "== [1/2] configure + build ($BUILD_DIR, clang, TERRAIN_FUZZ=ON, $JOBS jobs)"
  mkdir -p "$BUILD_DIR"
  if ! cmake -S "$SOURCE_DIR" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release \
         -DCMAKE_C_COMPILER="${CC:-clang}" -DCMAKE_CXX_COMPILER="${CXX:-clang++}" \
         -DTERRAIN_FUZZ=ON -DTERRAIN_BUILD_TESTS=OFF -DTERRAIN_BUILD_BENCHMARKS=OFF >"$BUILD_DIR/configure.log" 2>&1 \
     || ! cmake --build "$BUILD_DIR" -j "$JOBS" --target terrain_fuzzers; then
    tail -20 "$BUILD_DIR/configure.log"
    echo "[fuzz] build failed" >&2
    exit 2
  fi
fi
built=$(date +%s)

# Leak detection stays on (a leak per input is a finding); UBSan reports abort.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:symbolize=1:handle_abort=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export TERRAIN_SOURCE_DIR="$SOURCE_DIR"

echo "== [2/2] fuzzing ${#TARGETS[@]} targets, ${SECONDS_PER_TARGET} s each"
failed=0
rows=()
for t in "${TARGETS[@]}"; do
  bin="$BUILD_DIR/fuzz/$t"
  work="$BUILD_DIR/fuzz-corpus/$t"
  findings="$BUILD_DIR/fuzz-findings/$t"
  seeds="$SOURCE_DIR/tests/fuzz/corpus/$t"
  log="$BUILD_DIR/fuzz-logs/$t.log"
  mkdir -p "$work" "$findings" "$(dirname "$log")"
  status=ok
  # -max_total_time bounds the run; -timeout / -rss_limit_mb turn hangs and memory blow-ups
  # into findings; -seed fixed so that a run can be repeated; the first corpus dir receives
  # new inputs, the committed seeds are read only.
  # (The outer 2>/dev/null only silences bash's "Aborted" job message; the log has it all.)
  if ! { "$bin" "$work" "$seeds" -max_total_time="$SECONDS_PER_TARGET" -seed=1 \
        -max_len="${FUZZ_MAX_LEN:-65536}" -timeout="${FUZZ_TIMEOUT:-10}" \
        -rss_limit_mb="${FUZZ_RSS_LIMIT_MB:-2048}" -print_final_stats=1 \
        -artifact_prefix="$findings/" >"$log" 2>&1; } 2>/dev/null; then
    status=crash
    failed=1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  corpus=$(find "$work" -type f | wc -l)
  nfind=$(find "$findings" -type f | wc -l)
  line=$(printf '{"target": "%s", "seconds": %s, "executions": %s, "exec_per_s": %s, "corpus": %s, "coverage": %s, "findings": %s, "status": "%s"}' \
    "$t" "$SECONDS_PER_TARGET" "${execs:-0}" "${rate:-0}" "$corpus" "${cov:-0}" "$nfind" "$status")
  echo "$line"
  rows+=("$(printf '%-22s %12s %10s %8s %9s %9s  %s' "$t" "${execs:-0}" "${rate:-0}" "${cov:-0}" "$corpus" "$nfind" "$status")")
  if [ "$status" != ok ]; then
    grep -m1 -E '^==[0-9]+==ERROR|runtime error|SUMMARY|Test unit written|ALARM|deadly signal|out-of-memory|leak' "$log" | sed 's/^/    /' || true
    echo "    log: $log (last 60 lines:)"
    tail -60 "$log" | sed 's/^/    | /'
    for f in "$findings"/*; do
      [ -f "$f" ] || continue
      echo "    input: $f ($(stat -c %s "$f") bytes; reproduce: $bin $f)"
      od -A d -t x1z -v "$f" | head -64 | sed 's/^/    | /'
      echo "    base64 (first 64 KiB; base64 -d > input):"
      head -c 65536 "$f" | base64 -w 100 | sed 's/^/    | /'
    done
  fi
done
end=$(date +%s)
echo
printf '%-22s %12s %10s %8s %9s %9s  %s\n' target executions exec/s cov corpus findings status
for r in "${rows[@]}"; do echo "$r"; done
echo "[fuzz] build $((built - start)) s, fuzzing $((end - built)) s"
exit $failed
