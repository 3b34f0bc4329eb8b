#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer (gcc, the project's normal
# compiler), in a build directory of its own. Any sanitizer report fails the test that made it.
#   tests/sanitize/run-sanitized-tests.sh [BUILD_DIR] [--label LABEL] [extra ctest arguments]
# BUILD_DIR defaults to build-asan. With --label only the tests of that ctest label are built
# (and what they depend on) and run: `--label asan` is the CI subset (tests/sanitize/README.md).
# Environment: JOBS (default 2), CC/CXX (default gcc/g++).
set -euo pipefail
SOURCE_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUILD_DIR=${1:-build-asan}
shift || true
LABEL=""
if [ "${1:-}" = "--label" ]; then
  LABEL=$2
  shift 2
fi
JOBS=${JOBS:-2}
case "$BUILD_DIR" in /*) ;; *) BUILD_DIR="$SOURCE_DIR/$BUILD_DIR" ;; esac

# -O1 as the sanitizers' documentation recommends, frame pointers for usable stacks, -g1 for
# file:line in reports (full -g makes the link of every test binary slow); no -DNDEBUG, so
# assert() and Eigen's bounds checks are live too. UB is fatal (no recovery) so ctest sees it.
SAN_FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g1"

start=$(date +%s)
echo "== [1/2] configure + build ($BUILD_DIR, ASan+UBSan, $JOBS jobs)"
cmake -S "$SOURCE_DIR" -B "$BUILD_DIR" \
  -DCMAKE_BUILD_TYPE=Sanitize \
  -DCMAKE_C_COMPILER="${CC:-gcc}" -DCMAKE_CXX_COMPILER="${CXX:-g++}" \
  -DCMAKE_C_FLAGS_SANITIZE="$SAN_FLAGS" -DCMAKE_CXX_FLAGS_SANITIZE="$SAN_FLAGS" \
  -DCMAKE_EXE_LINKER_FLAGS_SANITIZE="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS_SANITIZE="-fsanitize=address,undefined" \
  -DTERRAIN_BUILD_TESTS=ON -DTERRAIN_BUILD_BENCHMARKS=OFF
if [ -n "$LABEL" ]; then
  # Test names are their executables' target names (terrain_add_gtest).
  mapfile -t targets < <(cd "$BUILD_DIR" && ctest -N -L "$LABEL" | sed -n 's/^ *Test *#[0-9]*: *//p')
  [ ${#targets[@]} -gt 0 ] || { echo "[sanitize] no test has label '$LABEL'" >&2; exit 2; }
  echo "[sanitize] label $LABEL: ${targets[*]}"
  cmake --build "$BUILD_DIR" -j "$JOBS" --target "${targets[@]}"
  set -- -L "$LABEL" "$@"
else
  cmake --build "$BUILD_DIR" -j "$JOBS"
fi
built=$(date +%s)

# Runtime options (ASAN_OPTIONS, LSAN_OPTIONS, UBSAN_OPTIONS; reasons in README.md).
. "$SOURCE_DIR/tests/sanitize/sanitizer-env.sh"

echo "== [2/2] tests"
status=0
(cd "$BUILD_DIR" && ctest --output-on-failure -j "$JOBS" --timeout 1200 "$@") || status=$?
end=$(date +%s)
echo "[sanitize] build $((built - start)) s, tests $((end - built)) s, exit $status"
exit $status
