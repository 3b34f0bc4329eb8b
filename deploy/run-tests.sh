#!/usr/bin/env bash
# The test command: installs the dependencies, builds (Release) and runs every test with ctest.
# Works from a fresh clone on Debian 12, as root (or with sudo).
#   deploy/run-tests.sh [extra ctest arguments, e.g. -R transport]
# Environment: BUILD_DIR (default: build), JOBS (default: number of cores).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}

echo "== [1/3] dependencies"
deploy/install-deps.sh

echo "== [2/3] build ($BUILD_DIR, Release, $JOBS jobs)"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$JOBS"

echo "== [3/3] tests"
# Shared-memory files of Fast DDS processes killed in an earlier, aborted run can make a new
# participant wait forever on a dead process's port mutex (deploy/dds/clean-stale-shm.py).
deploy/dds/clean-stale-shm.py
cd "$BUILD_DIR"
ctest --output-on-failure -j "$JOBS" --timeout 600 "$@"
