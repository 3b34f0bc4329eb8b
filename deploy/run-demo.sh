#!/usr/bin/env bash
# The main job. On a fresh Debian 12 machine: installs what is missing, builds (Release), runs
# what the pipeline has today and prints a summary; results go to the folder it names.
#   deploy/run-demo.sh [--out DIR]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
BUILD_DIR=${BUILD_DIR:-build}
OUT="$ROOT/out/demo-$(date +%Y%m%d-%H%M%S)"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) echo "run-demo: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"
BIN="$ROOT/$BUILD_DIR/bin"

step() { echo; echo "== $*"; }
failed=0

step "[1/4] dependencies"
deploy/install-deps.sh

step "[2/4] build ($BUILD_DIR, Release)"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release > "$OUT/cmake-configure.log"
cmake --build "$BUILD_DIR" -j "$(nproc)" > "$OUT/cmake-build.log" 2>&1 || { tail -30 "$OUT/cmake-build.log"; exit 1; }
echo "built $("$BIN/terrain" --version)"

step "[3/4] configuration and topics"
"$BIN/terrain" topics | tee "$OUT/topics.txt"
for f in deploy/config/transport.pbtxt; do
  "$BIN/terrain" config --message terrain.transport.TransportOptions "$f" || failed=1
done

step "[4/4] DDS between two processes (shared memory and UDP loopback)"
if "$BIN/bench_dds" --quick --domain 117 > "$OUT/dds_benchmark.json" 2> "$OUT/dds_benchmark.log"; then
  echo "wrote $OUT/dds_benchmark.json"
else
  echo "DDS benchmark FAILED (see $OUT/dds_benchmark.log)"; failed=1
fi

echo
echo "================ summary ================"
echo "version:        $("$BIN/terrain" --version)"
echo "topics:         $(($(wc -l < "$OUT/topics.txt") - 1))"
grep -o '"transport": "[a-z_]*", "bytes": [0-9]*, "rtt_p50_us": [0-9.]*' "$OUT/dds_benchmark.json" \
  | sed 's/"transport": "\([a-z_]*\)", "bytes": \([0-9]*\), "rtt_p50_us": \([0-9.]*\)/dds rtt p50:     \1 \2 B: \3 us/' || true
echo "pipeline:       the stages (ingest, pose bridge, octree, classifier, grid, planner) are"
echo "                not built yet; this run covered build, configuration and DDS transport."
echo "output folder:  $OUT"
echo "========================================="
exit $failed
