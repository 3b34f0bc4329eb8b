#!/usr/bin/env bash
# The main job: the whole pipeline on the built-in synthetic scene, as separate processes over DDS.
# On a fresh Debian 12 machine it installs what is missing, builds (Release), trains a
# classifier on simulator scenes when no model is present, renders the demo scene, launches
# the six services (ingest, pose bridge, octree, classifier, grid, planner), streams the frames,
# waits until the map is complete, requests plans (the paper's methods A, B and C), prints a
# summary and writes pictures to the output folder it names. Exits non-zero if a stage failed;
# every process is shut down cleanly.
#
#   deploy/run-demo.sh [--scene campus|park|plaza] [--seed N] [--size M] [--record FILE]
#                      [--rate R] [--out DIR] [--domain ID] [--model MODELDIR]
# --model: classify with that model (of `terrain train`) instead of build/models/outdoor.
# Installed (`cmake --install build --prefix P` puts this script at P/bin/terrain-demo): the
# same job with P's executables and P/share/terrain, nothing installed or built, the model in
# ${XDG_CACHE_HOME:-~/.cache}/terrain/models/outdoor, the output under the current directory.
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
BUILD_DIR=${BUILD_DIR:-build}
if [ -f "$HERE/../share/terrain/launch/single_host.json" ] && [ ! -f "$HERE/../CMakeLists.txt" ]; then
  INSTALLED=1
  PREFIX=$(cd "$HERE/.." && pwd)
  SHARE="$PREFIX/share/terrain"
  BIN="$PREFIX/bin"
  LAUNCHER="$BIN/terrain-launch"
  MODELS="${XDG_CACHE_HOME:-$HOME/.cache}/terrain/models"
  ROOT=$(pwd)
else
  INSTALLED=0
  cd "$HERE/.."
  ROOT=$(pwd)
  SHARE="$ROOT/deploy"
  BIN="$ROOT/$BUILD_DIR/bin"
  LAUNCHER="$ROOT/deploy/terrain-launch"
  MODELS="$ROOT/$BUILD_DIR/models"
fi
SCENE=campus
SEED=7
SIZE=12
RECORD=""
MODEL=""
RATE=3
DOMAIN=${TERRAIN_DEMO_DOMAIN:-117}
OUT="$ROOT/out/demo-$(date +%Y%m%d-%H%M%S)"
while [ $# -gt 0 ]; do
  case "$1" in
    --scene) SCENE=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    --size) SIZE=$2; shift 2 ;;
    --record) RECORD=$2; shift 2 ;;
    --rate) RATE=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --domain) DOMAIN=$2; shift 2 ;;
    --model) MODEL=$(cd "$2" && pwd); shift 2 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "run-demo: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$SCENE" in campus|park|plaza) ;; *) echo "run-demo: --scene must be campus, park or plaza" >&2; exit 2 ;; esac
mkdir -p "$OUT/logs" "$OUT/pictures"
OUT=$(cd "$OUT" && pwd)
T="$BIN/terrain"
export TERRAIN_DDS_DOMAIN=$DOMAIN
START_TIME=$(date +%s)
step() { echo; echo "== $*"; }
elapsed() { echo "$(( $(date +%s) - START_TIME )) s"; }

# The services run under deploy/terrain-launch with deploy/launch/single_host.json (the same
# supervisor and launch file as a real single-host deployment); the recorder, when asked for,
# runs next to it. Both get SIGTERM on the way out (the services flush, snapshot and export).
LAUNCHER_PID=""
RECORDER_PID=""
stop_services() {
  if [ -n "$LAUNCHER_PID" ]; then
    kill -TERM "$LAUNCHER_PID" 2>/dev/null || true
    wait "$LAUNCHER_PID" 2>/dev/null || true
    LAUNCHER_PID=""
  fi
  if [ -n "$RECORDER_PID" ]; then
    kill -TERM "$RECORDER_PID" 2>/dev/null || true
    wait "$RECORDER_PID" 2>/dev/null || true
    RECORDER_PID=""
  fi
}
cleanup() {
  local code=$?
  stop_services
  exit $code
}
trap cleanup EXIT INT TERM

# alive: the launcher runs and no service has exited, except terrain-ingest ending by itself
# when its frames are out (the launcher would restart a crashed service; for the demo that is
# a failure to report).
alive() {
  if [ -n "$LAUNCHER_PID" ] && ! kill -0 "$LAUNCHER_PID" 2>/dev/null; then
    echo; echo "terrain-launch ended (see $OUT/logs/launcher.log):"; tail -5 "$OUT/logs/launcher.log"
    return 1
  fi
  local died
  died=$(grep -E "^.*[a-z-]+ exited \(" "$OUT/logs/launcher.log" 2>/dev/null \
           | grep -v -E "ingest exited \(exit code 0\)" || true)
  if [ -n "$died" ]; then
    local name
    name=$(echo "$died" | head -1 | sed -E 's/.* ([a-z-]+) exited \(.*/\1/')
    echo; echo "$died" | head -3; echo "(see $OUT/logs/$name.log):"; tail -5 "$OUT/logs/$name.log"
    return 1
  fi
}
ingest_finished() { grep -q -E "ingest exited \(" "$OUT/logs/launcher.log" 2>/dev/null; }
counter() {  # counter SERVICE NAME: a heartbeat counter of a running service (0 if absent)
  local value=0
  for _ in 1 2 3; do  # heartbeats are best-effort: a listening window may miss one
    value=$("$T" status --wait 2.2 --json 2>/dev/null | python3 -c "
import json,sys
found=None
for h in json.load(sys.stdin):
    if h['service']=='$1': found=max(found or 0, h['counters'].get('$2',0))
print(-1 if found is None else found)")
    [ "$value" != "-1" ] && break
  done
  [ "$value" = "-1" ] && value=0
  echo "$value"
}

if [ "$INSTALLED" = 1 ]; then
  step "[1-2/7] installed in $PREFIX: $("$T" --version)"
else
  step "[1/7] dependencies"
  deploy/install-deps.sh

  step "[2/7] build ($BUILD_DIR, Release)"
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release > "$OUT/logs/cmake-configure.log"
  cmake --build "$BUILD_DIR" -j "$(nproc)" > "$OUT/logs/cmake-build.log" 2>&1 || { tail -30 "$OUT/logs/cmake-build.log"; exit 1; }
  echo "built $("$T" --version) in $(elapsed)"
fi

step "[3/7] classifier model"
if [ -n "$MODEL" ]; then
  [ -f "$MODEL/model.json" ] || { echo "run-demo: $MODEL holds no model.json (a model of terrain train)" >&2; exit 2; }
  echo "using the model in $MODEL (--model)"
else
  MODEL="$MODELS/outdoor"
  # A model of another format (classifier/lib model.h kModelFormatVersion) is trained again.
  if [ -f "$MODEL/model.json" ] && ! python3 -c "
import json, sys; sys.exit(0 if json.load(open('$MODEL/model.json')).get('format_version') == 2 else 1)"; then
    echo "the model in $MODEL is of an older format: training a new one"
    rm -rf "$MODEL"
  fi
  if [ -f "$MODEL/model.json" ]; then
    echo "using the model in $MODEL (delete it to retrain)"
  else
    # Training maps: the three outdoor presets with seeds 1 and 2, disjoint from the demo's scene
    # (seed 7 by default) and from the seeds the README reports as held out (101-103).
    # (v2: maps whose blocks count "no class" votes, which the no-class detector learns from)
    TRAIN="$MODELS/training-v2"
    mkdir -p "$TRAIN"
    maps=()
    for s in campus park plaza; do
      for n in 1 2; do
        [ -f "$TRAIN/map_${s}_$n/blocks.pb" ] || {
          "$T" sim --scene $s --seed $n --size-x 10 --size-y 10 --out "$TRAIN/ds_${s}_$n" > "$OUT/logs/train-sim-${s}-$n.log" 2>&1
          "$T" map --dataset "$TRAIN/ds_${s}_$n" --out "$TRAIN/map_${s}_$n" > "$OUT/logs/train-map-${s}-$n.log" 2>&1
          rm -rf "$TRAIN/ds_${s}_$n"
        }
        maps+=("$TRAIN/map_${s}_$n")
        echo "training map $s seed $n ready ($(elapsed))"
      done
    done
    "$T" train --maps "${maps[@]}" --out "$MODEL" 2>&1 | tee "$OUT/logs/train.log" | grep -E "INFO.*(trained|accuracy|saved)" || true
    [ -f "$MODEL/model.json" ] || { echo "training FAILED (see $OUT/logs/train.log)"; exit 1; }
  fi
fi

step "[4/7] the $SCENE scene (seed $SEED, ${SIZE} m x ${SIZE} m)"
DATASET="$OUT/dataset"
"$T" sim --scene "$SCENE" --seed "$SEED" --size-x "$SIZE" --size-y "$SIZE" --out "$DATASET" > "$OUT/logs/sim.log" 2>&1 || { tail "$OUT/logs/sim.log"; exit 1; }
FRAMES=$(ls "$DATASET/rgb" | wc -l)
echo "$(tail -1 "$OUT/logs/sim.log")"
read -r SX SY SYAW GX GY GYAW < <(python3 -c "
import json; g=json.load(open('$DATASET/gt/grid.json')); print(*g['start'], *g['goal'])")

step "[5/7] services on DDS domain $DOMAIN"
"$SHARE/dds/clean-stale-shm.py" --quiet  # shared-memory files of killed Fast DDS processes
if [ -n "$RECORD" ]; then
  # --foxglove: the file opens in Foxglove as a scene (map, plans, camera pose); replay ignores
  # those derived channels.
  "$BIN/terrain-recorder" record --foxglove --out "$RECORD" > "$OUT/logs/recorder.log" 2>&1 &
  RECORDER_PID=$!
  echo "started recorder (pid $RECORDER_PID)"
fi
# Ingest paced at RATE x the recorded rate (the simulator's hand-held camera: 2 frames/s) on the
# reliable profile, so no frame is lost while the octree integrates; it waits for the octree
# and the pose bridge before its first frame.
"$LAUNCHER" --launch "$SHARE/launch/single_host.json" --state-dir "$OUT" --bin-dir "$BIN" \
  --set DATASET="$DATASET" --set MODEL="$MODEL" --set FRAMES_QOS=sensor_stream_reliable \
  --set INGEST_ARGS="--dataset $DATASET --rate $RATE --min-subscribers 2" \
  --set POSE_ARGS="--groundtruth $DATASET" > "$OUT/logs/launcher.log" 2>&1 &
LAUNCHER_PID=$!
sleep 2
grep -E "started [a-z-]+ \(pid" "$OUT/logs/launcher.log" | sed -E 's/^.*(started [a-z-]+ \(pid [0-9]+\)).*/\1/' || true
alive
echo "live operator view while the demo runs: http://127.0.0.1:8765/ (terrain-foxglove-bridge; Foxglove: ws://127.0.0.1:8765)"

step "[6/7] streaming $FRAMES frames and building the map"
integrated=0
for _ in $(seq 1 600); do
  alive || exit 1
  n=$(counter terrain-octree frames_integrated)
  [ "$n" -gt "$integrated" ] && integrated=$n
  printf "\r  frames integrated: %s / %s (%s)   " "$integrated" "$FRAMES" "$(elapsed)"
  [ "$integrated" -ge "$FRAMES" ] && break
done
echo
for _ in $(seq 1 300); do ingest_finished && break; alive || exit 1; sleep 0.2; done
alive || { echo "terrain-ingest FAILED (see $OUT/logs/ingest.log)"; exit 1; }
[ "$integrated" -ge "$FRAMES" ] || { echo "the octree integrated only $integrated of $FRAMES frames"; exit 1; }
# The map is complete when labels and tiles stop changing.
prev=""
for _ in $(seq 1 300); do
  alive || exit 1
  now="$(counter terrain-classifier label_batches_published) $(counter terrain-grid tiles_published)"
  printf "\r  labels / tiles published: %s (%s)   " "$now" "$(elapsed)"
  if [ "$now" = "$prev" ]; then stable=$((stable + 1)); else stable=0; fi
  prev=$now
  [ "${stable:-0}" -ge 3 ] && break
done
echo
echo "map complete after $(elapsed)"

step "[7/7] plans from start ($SX, $SY) to goal ($GX, $GY)"
plan_ok=1
for method in A B C; do
  args=()
  case $method in
    B) args+=(--geometric-only) ;;
    C) args+=(--weights "$SHARE/config/weights/prefer_grass.pbtxt") ;;
  esac
  if "$T" request --id "demo$method" --start "$SX,$SY,$SYAW" --goal "$GX,$GY,$GYAW" "${args[@]}" \
       --out "$OUT/plan_$method.json" > "$OUT/logs/request-$method.log" 2>&1; then
    echo "plan $method: ok"
  else
    echo "plan $method: FAILED ($(tail -1 "$OUT/logs/request-$method.log"))"; plan_ok=0
  fi
done
CLASSIFIED=$(counter terrain-classifier blocks_classified)
DROPPED=$(counter terrain-octree frames_dropped_buffer_full)
TILES=$(counter terrain-grid tiles_published)

# Shut the services down (the grid exports itself, the octree writes its snapshot).
stop_services

# Offline evaluation on the same frames (ground-truth block labels from the dataset's labels/).
"$T" map --dataset "$DATASET" --out "$OUT/map_offline" > "$OUT/logs/map-offline.log" 2>&1
"$T" eval --model "$MODEL" --maps "$OUT/map_offline" --json --png "$OUT/pictures/confusion.png" > "$OUT/eval.json" 2> "$OUT/logs/eval.log"
"$T" compare --grid "$OUT/grid_export" --truth "$DATASET/gt" --json > "$OUT/grid_vs_truth.json"
plans=()
for m in A B C; do [ -f "$OUT/plan_$m.json" ] && plans+=(--path "$OUT/plan_$m.json"); done
"$T" render --grid "$OUT/grid_export" "${plans[@]}" --out "$OUT/pictures" > "$OUT/logs/render.log" 2>&1
"$T" render --grid "$DATASET/gt" "${plans[@]}" --out "$OUT/pictures/ground_truth" > "$OUT/logs/render-gt.log" 2>&1

python3 - "$OUT" "$FRAMES" "$integrated" "$CLASSIFIED" "$TILES" "$(elapsed)" "$DROPPED" <<'PY'
import json, os, sys
out, frames, integrated, classified, tiles, elapsed, dropped = sys.argv[1:]
ev = json.load(open(f"{out}/eval.json"))
cmp = json.load(open(f"{out}/grid_vs_truth.json"))
print("\n================ summary ================")
print(f"frames:          {integrated} of {frames} integrated by terrain-octree ({dropped} dropped)")
print(f"blocks:          {classified} classified by terrain-classifier; {tiles} grid tiles published")
names = {"svm": "SVM", "rt": "RT", "rt_crf": "RT+CRF"}
print(f"accuracy vs ground truth ({ev.get('protocol', 'service path')}: every block classified as terrain-classifier does, "
      "labelled blocks scored): " +
      ", ".join(f"{names[k]} {100*ev[k]['accuracy']:.1f} %" for k in ("svm", "rt", "rt_crf") if k in ev) +
      (f"; RT+CRF probabilities: expected calibration error {ev['rt_crf']['calibration']['ece']:.3f}" if "rt_crf" in ev else ""))
ground = [c for n, c in cmp["per_class"].items() if n in ("grass", "leaves", "pavement", "asphalt", "concrete", "floor", "wood", "sandstone")]
gcells = sum(c["cells"] for c in ground)
gwithin = sum(c["cells"] * c["within_tolerance"] for c in ground) / gcells if gcells else 0
print(f"grid:            {cmp['observed_cells']} cells observed ({100*cmp['coverage']:.1f} % of the scene's ground truth); "
      f"{100*gwithin:.1f} % of the ground cells within 2 cm of the true height (trees/bushes/walls are cut at the "
      f"robot's height); labels agree with the ground truth on {100*cmp['label_agreement']:.1f} % of the cells")
print("cell labels:     " + ", ".join(f"{n} {100*c['label_agreement']:.0f} %" for n, c in cmp["per_class"].items() if c["cells"] > 0))
print(f"{'plan':<6}{'status':<10}{'length':>9}{'time':>9}{'P(grass)':>10}{'P(pavement)':>13}{'P(asphalt)':>12}{'states':>8}")
names = {"A": "A semantic", "B": "B geometry", "C": "C grass"}
for m in "ABC":
    p = f"{out}/plan_{m}.json"
    if not os.path.exists(p):
        print(f"{m:<6}missing"); continue
    j = json.load(open(p)); cp = j["class_probability"]
    print(f"{m:<6}{j['status']:<10}{j['length_m']:>8.2f}m{j['planning_time_s']:>8.2f}s{cp.get('grass',0):>10.2f}"
          f"{cp.get('pavement',0):>13.2f}{cp.get('asphalt',0):>12.2f}{len(j.get('states',[])):>8}")
print(f"pictures:        {out}/pictures (classes.png, elevation.png, spherical_variance.png, confusion.png, ground_truth/)")
print(f"output folder:   {out}")
print(f"total time:      {elapsed}")
print("=========================================")
PY
[ $plan_ok -eq 1 ] || exit 1
