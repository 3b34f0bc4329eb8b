#!/usr/bin/env bash
# The CI sanitizer stage: ONE clang build with ASan + UBSan + libFuzzer coverage
# (-DTERRAIN_FUZZ=ON) that produces both the unit tests of ctest label `asan` and the ten
# libFuzzer targets of tests/fuzz; then runs those tests and each fuzzer for a bounded time on
# its seed corpus.
#   tests/sanitize/run-ci-sanitizers.sh [BUILD_DIR] [FUZZ_SECONDS]
# BUILD_DIR defaults to build-ci-san, FUZZ_SECONDS (per fuzz target) to 20.
# Only the asan-labelled test executables (and what they depend on) and target terrain_fuzzers
# are built, not the whole project. Exit status: 0 when the tests pass and no fuzzer found
# anything; 1 when a test failed or a fuzzer found a crash / sanitizer report / leak / timeout /
# OOM (run-fuzz.sh prints the report and the crashing input, which stays in
# BUILD_DIR/fuzz-findings/<target>/); 2 on a configure or build error. The fuzzers run even when
# a test failed, so one CI run reports both.
# Environment: JOBS (default 2), CC / CXX (default clang / clang++).
#
# The build: -O1 and no -DNDEBUG (asserts and Eigen's checks live), like the gcc stage
# (run-sanitized-tests.sh) this replaces in CI; the sanitizer flags are TERRAIN_FUZZ's
# (-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all, every target). The
# tests link -fsanitize=address,undefined only (their main is gtest's; the coverage callbacks of
# fuzzer-no-link have no-op defaults in the ASan runtime); only the fuzz executables link
# -fsanitize=fuzzer (libFuzzer's main). Clang's -fsanitize=undefined also has checks gcc's does
# not (float-cast-overflow, function): the same sanitizers as the gcc stage, plus those checks.
#
# Time budget: this stage replaced the gcc asan stage (run-sanitized-tests.sh --label asan) in CI
# and may cost at most that plus ~4 min. Measured from an empty build dir on the 2-core machine
# while other sessions were building (tests/sanitize/README.md): clang build 491 s / 873 s in
# two runs, tests 28-51 s, fuzzing 216-218 s; gcc stage 767 s (985 s earlier) + 31-36 s. The
# clang build of tests + fuzzers needs less CPU than gcc's of the tests alone, so the extra cost
# is the fuzzing: 10 x 20 s + start-up, about 3.6 min. Hence 20 s per fuzzer -- a smoke run that
# replays the seeds and the findings' inputs and catches shallow new bugs. Lower FUZZ_SECONDS
# if the build grows; longer fuzzing stays a local job: tests/fuzz/run-fuzz.sh build-fuzz 60.
set -euo pipefail
SOURCE_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUILD_DIR=${1:-build-ci-san}
FUZZ_SECONDS=${2:-20}
JOBS=${JOBS:-2}
case "$BUILD_DIR" in /*) ;; *) BUILD_DIR="$SOURCE_DIR/$BUILD_DIR" ;; esac

start=$(date +%s)
echo "== [1/3] configure + build ($BUILD_DIR, clang, ASan+UBSan+fuzzer coverage, $JOBS jobs)"
mkdir -p "$BUILD_DIR"
if ! cmake -S "$SOURCE_DIR" -B "$BUILD_DIR" \
       -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_C_FLAGS_SANITIZE="-O1" -DCMAKE_CXX_FLAGS_SANITIZE="-O1" \
       -DCMAKE_C_COMPILER="${CC:-clang}" -DCMAKE_CXX_COMPILER="${CXX:-clang++}" \
       -DTERRAIN_FUZZ=ON -DTERRAIN_BUILD_TESTS=ON -DTERRAIN_BUILD_BENCHMARKS=OFF \
       >"$BUILD_DIR/configure.log" 2>&1; then
  tail -30 "$BUILD_DIR/configure.log"
  echo "[ci-sanitizers] configure failed" >&2
  exit 2
fi
# Test names are their executables' target names (terrain_add_gtest).
mapfile -t tests < <(cd "$BUILD_DIR" && ctest -N -L asan | sed -n 's/^ *Test *#[0-9]*: *//p')
[ ${#tests[@]} -gt 0 ] || { echo "[ci-sanitizers] no test has label 'asan'" >&2; exit 2; }
echo "[ci-sanitizers] label asan: ${tests[*]}"
# The test binaries: a sharded test <name>_<i>of<n> runs the binary <name>.
mapfile -t targets < <(printf '%s\n' "${tests[@]}" | sed 's/_[0-9]*of[0-9]*$//' | sort -u)
if ! cmake --build "$BUILD_DIR" -j "$JOBS" --target "${targets[@]}" terrain_fuzzers; then
  echo "[ci-sanitizers] build failed" >&2
  exit 2
fi
built=$(date +%s)

echo "== [2/3] tests (label asan)"
. "$SOURCE_DIR/tests/sanitize/sanitizer-env.sh"
test_status=0
(cd "$BUILD_DIR" && ctest --output-on-failure -j "$JOBS" --timeout 1200 -L asan) || test_status=$?
tested=$(date +%s)

echo "== [3/3] fuzzers, $FUZZ_SECONDS s each"
fuzz_status=0
FUZZ_NO_BUILD=1 "$SOURCE_DIR/tests/fuzz/run-fuzz.sh" "$BUILD_DIR" "$FUZZ_SECONDS" || fuzz_status=$?
end=$(date +%s)

echo "[ci-sanitizers] build $((built - start)) s, tests $((tested - built)) s (exit $test_status)," \
     "fuzzing $((end - tested)) s (exit $fuzz_status), total $((end - start)) s"
[ "$fuzz_status" -eq 2 ] && exit 2
[ "$test_status" -eq 0 ] && [ "$fuzz_status" -eq 0 ] || exit 1
