#!/usr/bin/env bash
# foxglove_operator_test: terrain-foxglove-bridge on a real pipeline, seen by Foxglove's official
# client library and by the operator page in headless Chromium (tests/integration/foxglove_node/check.mjs).
#
#   foxglove_operator_test.sh BUILD_DIR      (ctest sets TERRAIN_DDS_DOMAIN and TEST_TMPDIR)
#
# A 6 m x 6 m campus (the smallest it renders), 20 frames of its walk and a small model trained on its own map; the services
# of deploy/launch/single_host.json but the ingest under deploy/terrain-launch (the bridge on an
# ephemeral port, with its camera); the node check connects, subscribes, and only then are the
# frames streamed (terrain-ingest, waiting for the octree, the pose bridge and the bridge). The
# check then decodes a RawImage, Grids and a plan for the goal it publishes, and drives the
# page: the class map drawn, a plan drawn, a click that sets a goal whose plan comes back.
# Artefacts in TEST_TMPDIR: operator_map.png, operator_plan.png, check.json, the services' logs.
set -euo pipefail
BUILD=$(cd "${1:?usage: foxglove_operator_test.sh BUILD_DIR}" && pwd)
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BIN="$BUILD/bin"
WORK="${TEST_TMPDIR:-$BUILD/test_tmp/foxglove_operator_test}"
NODE_DIR="$BUILD/test_tmp/foxglove_node"  # npm packages, kept between runs
: "${TERRAIN_DDS_DOMAIN:?set by ctest}"
export TERRAIN_DDS_DOMAIN
T0=$(date +%s.%N)
step() { awk -v now="$(date +%s.%N)" -v t0="$T0" -v what="$*" 'BEGIN { printf "[foxglove_operator_test %5.1f s] %s\n", now - t0, what }'; }
fail() { echo "FAIL: $*" >&2; exit 1; }

command -v node > /dev/null && command -v npm > /dev/null || fail "Node.js and npm are needed (deploy/install-deps.sh)"
CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
[ -x "$CHROMIUM" ] || fail "$CHROMIUM not found: the browser test needs Debian's chromium (deploy/install-deps.sh)"
export CHROMIUM

rm -rf "$WORK"
mkdir -p "$WORK" "$NODE_DIR"
LAUNCHER_PID=
cleanup() {
  if [ -n "$LAUNCHER_PID" ] && kill -0 "$LAUNCHER_PID" 2> /dev/null; then
    kill -TERM "$LAUNCHER_PID"
    wait "$LAUNCHER_PID" || true
  fi
}
trap cleanup EXIT

step "npm packages"
cp "$ROOT/tests/integration/foxglove_node/package.json" "$ROOT/tests/integration/foxglove_node/package-lock.json" \
   "$ROOT/tests/integration/foxglove_node/check.mjs" "$NODE_DIR/"
if ! cmp -s "$NODE_DIR/package-lock.json" "$NODE_DIR/node_modules/.package-lock.json.installed" 2> /dev/null; then
  (cd "$NODE_DIR" && npm ci --no-audit --no-fund --loglevel=error) || fail "npm ci in $NODE_DIR"
  cp "$NODE_DIR/package-lock.json" "$NODE_DIR/node_modules/.package-lock.json.installed"
fi

step "dataset (6 m x 6 m campus, 20 frames) and model"
"$BIN/terrain" sim --scene campus --seed 5 --size-x 6 --size-y 6 --frames 20 --out "$WORK/dataset" > "$WORK/sim.log" 2>&1 \
  || { cat "$WORK/sim.log"; fail "terrain sim"; }
"$BIN/terrain" map --dataset "$WORK/dataset" --out "$WORK/training_map" > "$WORK/map.log" 2>&1 \
  || { cat "$WORK/map.log"; fail "terrain map"; }
"$BIN/terrain" train --maps "$WORK/training_map" --out "$WORK/model" --trees 10 --seed 3 --progress-period 0 \
  > "$WORK/train.log" 2>&1 || { cat "$WORK/train.log"; fail "terrain train"; }

step "services (deploy/launch/single_host.json without the ingest, domain $TERRAIN_DDS_DOMAIN)"
python3 "$ROOT/deploy/dds/clean-stale-shm.py" > /dev/null 2>&1 || true
"$ROOT/deploy/terrain-launch" --launch "$ROOT/deploy/launch/single_host.json" --state-dir "$WORK/state" --bin-dir "$BIN" \
  --only octree,classifier,grid,planner,foxglove-bridge,pose-bridge \
  --set DATASET="$WORK/dataset" --set MODEL="$WORK/model" --set FOXGLOVE_PORT=0 --set FOXGLOVE_ARGS= \
  > "$WORK/launch.log" 2>&1 &
LAUNCHER_PID=$!
PORT=
for _ in $(seq 1 300); do
  PORT=$(sed -n 's/.*terrain-foxglove-bridge ready on port \([0-9]*\).*/\1/p' "$WORK/state/logs/foxglove-bridge.log" 2> /dev/null | tail -1 || true)
  [ -n "$PORT" ] && break
  kill -0 "$LAUNCHER_PID" 2> /dev/null || { cat "$WORK/launch.log"; fail "terrain-launch exited"; }
  sleep 0.1
done
[ -n "$PORT" ] || { cat "$WORK/launch.log" "$WORK/state/logs/foxglove-bridge.log"; fail "the bridge did not report its port"; }
step "bridge on port $PORT; the node check connects"

node "$NODE_DIR/check.mjs" "$PORT" "$WORK" > "$WORK/check.json" 2> "$WORK/check.log" &
CHECK_PID=$!
for _ in $(seq 1 300); do
  [ -e "$WORK/subscribed" ] && break
  kill -0 "$CHECK_PID" 2> /dev/null || break
  sleep 0.1
done
[ -e "$WORK/subscribed" ] || { wait "$CHECK_PID" || true; cat "$WORK/check.log" "$WORK/check.json"; fail "the node check did not subscribe"; }

step "frames (terrain-ingest: octree, pose bridge and bridge subscribed)"
"$BIN/terrain-ingest" --config "$ROOT/deploy/config/ingest.pbtxt" --qos-profile sensor_stream_reliable \
  --dataset "$WORK/dataset" --rate 4 --min-subscribers 3 > "$WORK/ingest.log" 2>&1 \
  || { cat "$WORK/ingest.log"; fail "terrain-ingest"; }
touch "$WORK/ingest_done"

step "waiting for the node check (client library, then Chromium)"
CHECK_CODE=0
wait "$CHECK_PID" || CHECK_CODE=$?
cat "$WORK/check.log"
cat "$WORK/check.json"
[ "$CHECK_CODE" = 0 ] || {
  tail -n 30 "$WORK/state/logs/"*.log
  fail "node check (exit $CHECK_CODE): $(cat "$WORK/check.json")"
}
grep -q '"ok":true' "$WORK/check.json" || fail "check.json without ok"
[ -s "$WORK/operator_map.png" ] && [ -s "$WORK/operator_plan.png" ] || fail "no screenshots"

step "stopping the services"
kill -TERM "$LAUNCHER_PID"
wait "$LAUNCHER_PID" || { cat "$WORK/launch.log"; fail "terrain-launch did not stop cleanly"; }
LAUNCHER_PID=
step "ok; screenshots in $WORK"
