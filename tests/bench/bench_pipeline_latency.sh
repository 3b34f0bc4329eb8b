#!/usr/bin/env bash
# Frame -> labelled tile latency of the six services as separate processes on one machine
# (deploy/terrain-launch with deploy/launch/single_host.json, shared memory + UDP), with
# terrain-ingest streaming a simulator walk (512 x 424 Kinect-v2-sized frames) at a fixed rate.
# Prints one JSON line: `terrain latency --json` (frame -> tile, frame -> labelled
# tile, per stage; see its header), the octree's frame counters (frames_dropped_buffer_full),
# the rate, the frames and the machine's load average.
#   tests/bench/bench_pipeline_latency.sh [BUILD_DIR] [--fps HZ] [--work DIR] [--config-dir DIR]
#       [--scene S --seed N --size M]
# --work DIR keeps the dataset and model between runs (made once: terrain sim, map, train as in
# tests/system/robot_workstation_test.sh); --config-dir replaces deploy/config (A/B of options).
# DDS domain: TERRAIN_DDS_DOMAIN (default 141).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BUILD="$ROOT/build"
if [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; then BUILD="$(cd "$1" && pwd)"; shift; fi
FPS=15
WORK=""
CONFIG_DIR=""
SCENE=campus
SEED=5
SIZE=8
SETTLE_S=${SETTLE_S:-120}  # [s] bound on each wait
while [ $# -gt 0 ]; do
  case "$1" in
    --fps) FPS=$2; shift 2 ;;
    --work) WORK=$2; shift 2 ;;
    --config-dir) CONFIG_DIR="$(cd "$2" && pwd)"; shift 2 ;;
    --scene) SCENE=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    --size) SIZE=$2; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
BIN="$BUILD/bin"
T="$BIN/terrain"
export TERRAIN_DDS_DOMAIN=${TERRAIN_DDS_DOMAIN:-141}
[ -n "$WORK" ] || WORK="$(mktemp -d)"
mkdir -p "$WORK"
RUN="$WORK/run_$$"
PIDS=()
cleanup() {
  local code=$?
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill -TERM "$p" 2> /dev/null || true; done
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && { timeout 60 tail --pid="$p" -f /dev/null || kill -KILL "$p"; } 2> /dev/null || true; done
  exit $code
}
trap cleanup EXIT INT TERM
fail() {
  echo "FAIL: $*" >&2
  for log in "$RUN"/logs/*.log; do [ -f "$log" ] && { echo "--- $log" >&2; tail -n 4 "$log" >&2; }; done
  exit 1
}
counter() {  # counter SERVICE NAME: largest value seen on the domain (0: not seen)
  local value=-1
  for _ in 1 2 3; do
    value=$("$T" status --wait 1.2 --json 2> /dev/null | python3 -c "
import json, sys
values = [h['counters'].get('$2', 0) for h in json.load(sys.stdin) if h['service'] == '$1']
print(max(values) if values else -1)" || echo -1)
    [ "$value" != "-1" ] && break
  done
  [ "$value" = "-1" ] && value=0
  echo "$value"
}

DATA="$WORK/dataset_${SCENE}_${SEED}_${SIZE}"
MODEL="$WORK/model_${SCENE}_${SEED}_${SIZE}"
if [ ! -f "$MODEL/model.json" ]; then
  echo "dataset and model ($SCENE seed $SEED, ${SIZE} m x ${SIZE} m) in $WORK" >&2
  rm -rf "$DATA" "$MODEL" "$WORK/map_${SCENE}_${SEED}_${SIZE}"
  "$T" sim --scene "$SCENE" --seed "$SEED" --size-x "$SIZE" --size-y "$SIZE" --out "$DATA" > "$WORK/sim.log" 2>&1
  "$T" map --dataset "$DATA" --out "$WORK/map_${SCENE}_${SEED}_${SIZE}" > "$WORK/map.log" 2>&1
  "$T" train --maps "$WORK/map_${SCENE}_${SEED}_${SIZE}" --out "$MODEL" --trees 20 --seed 3 --progress-period 0 \
    > "$WORK/train.log" 2>&1
fi
FRAMES=$(ls "$DATA/rgb" | wc -l)
python3 "$ROOT/deploy/dds/clean-stale-shm.py" > /dev/null 2>&1 || true

ARGS=(--bin-dir "$BIN" --state-dir "$RUN" --set DATASET="$DATA" --set MODEL="$MODEL"
      --set "INGEST_ARGS=--dataset $DATA --fps $FPS --min-subscribers 2")
[ -n "$CONFIG_DIR" ] && ARGS+=(--set "TERRAIN_CONFIG_DIR=$CONFIG_DIR")
"$T" latency --json --period 0 > "$RUN.latency.json" 2> "$RUN.latency.log" &
PIDS+=($!); LAT=$!
load_start=$(cut -d' ' -f1-3 /proc/loadavg)
"$ROOT/deploy/terrain-launch" --launch "$ROOT/deploy/launch/single_host.json" "${ARGS[@]}" > "$RUN.launch.log" 2>&1 &
PIDS+=($!); LAUNCH=$!

# Until every frame is integrated (or dropped) and labels / tiles stopped changing.
deadline=$((SECONDS + SETTLE_S))
while [ $SECONDS -lt $deadline ]; do
  n=$(counter terrain-octree frames_integrated)
  d=$(counter terrain-octree frames_dropped_buffer_full)
  s=$(counter terrain-octree frames_skipped_interval)  # input.min_frame_interval_s
  [ "$s" -ge 0 ] && d=$((d + s))
  [ $((n + d)) -ge "$FRAMES" ] && break
  kill -0 $LAUNCH 2> /dev/null || fail "the launcher stopped"
done
[ $((n + d)) -ge "$FRAMES" ] || fail "the octree integrated $n of $FRAMES frames ($d dropped or skipped) in $SETTLE_S s"
prev="" stable=0 deadline=$((SECONDS + SETTLE_S))
while [ $SECONDS -lt $deadline ]; do
  now="$(counter terrain-classifier label_batches_published) $(counter terrain-grid tiles_published)"
  if [ "$now" = "$prev" ]; then stable=$((stable + 1)); else stable=0; fi
  prev=$now
  [ $stable -ge 2 ] && break
done
load_end=$(cut -d' ' -f1-3 /proc/loadavg)
kill -TERM $LAT; wait $LAT || true
kill -TERM $LAUNCH; wait $LAUNCH || true
python3 - "$RUN.latency.json" "$FPS" "$FRAMES" "$load_start" "$load_end" "$SCENE" "$SEED" "$SIZE" "${CONFIG_DIR:-deploy/config}" << 'EOF'
import json, sys
path, fps, frames, load_start, load_end, scene, seed, size, config = sys.argv[1:]
r = json.load(open(path))
out = {"fps": float(fps), "frames": int(frames), "dataset": f"{scene} seed {seed}, {size} m x {size} m, 512x424",
       "config": config, "frame_to_labelled_tile": r.get("frame_to_labelled_tile"),
       "frame_to_tile": {k: r[k] for k in ("tiles", "p50_ms", "p90_ms", "p99_ms", "max_ms", "mean_ms")},
       "frames_dropped_buffer_full": r.get("octree", {}).get("frames_dropped_buffer_full"),
       "octree": r.get("octree"), "stages": r.get("stages"),
       "labelled_regions_unanswered": r.get("labelled_regions_unanswered"),
       "loadavg_start": load_start, "loadavg_end": load_end}
print(json.dumps(out))
EOF
rm -rf "$WORK/last_logs"; mv "$RUN/logs" "$WORK/last_logs"; rm -rf "$RUN"  # the services' logs of the last run stay
