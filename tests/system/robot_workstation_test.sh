#!/usr/bin/env bash
# System test of the robot + workstation split, with two network namespaces joined by
# a link that delays every packet by 20 ms and drops 2 % in each direction (link_emulator.py,
# netem in user space over two TUN devices: this CI's kernel has no sch_netem):
#   robot       10.231.0.1  deploy/launch/robot.json        ingest, pose bridge, octree
#   workstation 10.231.0.2  deploy/launch/workstation.json  Discovery Server, classifier, grid, planner
# UDP only (terrain_participant_wifi), discovery through the Discovery Server (no multicast route
# exists in the namespaces, so simple discovery could not work). The same dataset also runs on one
# machine (deploy/launch/single_host.json, shared memory + UDP). Checked: the octree and grid of
# the split run equal the single-machine run's (terrain digest), the plans are the same, the
# robot->workstation traffic (TUN device counters) is reported, and no frame is lost.
# Fault: while the robot streams, the link is cut for LINK_CUT_S seconds (default 30; 0 = no
# cut) and restored: the participants lose each other (lease 20 s), rediscover through
# the Discovery Server, and the transient-local map state converges to the same map and plan.
#   tests/system/robot_workstation_test.sh BUILD_DIR
# Needs root (ip netns, tc); exits 77 (skipped) without it.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BUILD="$(cd "${1:-$ROOT/build}" && pwd)"
BIN="$BUILD/bin"
T="$BIN/terrain"
LAUNCH="$ROOT/deploy/terrain-launch"
export TERRAIN_DDS_DOMAIN=${TERRAIN_DDS_DOMAIN:-165}
DELAY_MS=${LINK_DELAY_MS:-20}
LOSS=${LINK_LOSS:-0.02}
CUT_S=${LINK_CUT_S:-30}
SETTLE_S=${SETTLE_S:-180}  # [s] bound on each wait for the map to settle

if [ "$(id -u)" != 0 ]; then echo "SKIP: needs root for network namespaces"; exit 77; fi
for tool in ip python3; do
  command -v $tool > /dev/null || { echo "SKIP: $tool not installed"; exit 77; }
done

WORK="${TEST_TMPDIR:-$(mktemp -d)}/robot_workstation"
rm -rf "$WORK"; mkdir -p "$WORK"
NS_R="terrain_robot_$$"
NS_W="terrain_ws_$$"
PIDS=()
cleanup() {
  local code=$?
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill -TERM "$p" 2> /dev/null || true; done
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && { timeout 60 tail --pid="$p" -f /dev/null || kill -KILL "$p"; } 2> /dev/null || true; done
  ip netns del "$NS_R" 2> /dev/null || true
  ip netns del "$NS_W" 2> /dev/null || true
  exit $code
}
trap cleanup EXIT INT TERM
STARTED=$SECONDS
step() { echo; echo "== [$((SECONDS - STARTED)) s] $*"; }
# fail MESSAGE: says what failed and shows the end of every service log of the run so far, so a
# failure on CI tells where the pipeline stood.
fail() {
  echo "FAIL [$((SECONDS - STARTED)) s]: $*"
  for log in "$WORK"/*/logs/*.log "$WORK"/*_launch.log; do
    [ -f "$log" ] || continue
    echo "--- ${log#$WORK/}: its last warnings and errors, then its last lines"
    grep -E " (WARN|ERROR) " "$log" | tail -n 4 || true
    tail -n 4 "$log"
  done
  exit 1
}

# counter NS SERVICE NAME: the largest value of a heartbeat counter seen on the domain (0 if the
# service is not seen). Heartbeats are best effort and a fresh `terrain status` participant may
# discover a busy service late: a listening window that saw no heartbeat of SERVICE is tried
# again (up to 3 windows), so that one missed heartbeat does not read as the counter being 0
# (which made the settle check below see "changes" on a loaded machine).
counter() {
  local ns=$1 service=$2 name=$3 value=-1
  local run=()
  [ -n "$ns" ] && run=(ip netns exec "$ns" env ROS_DISCOVERY_SERVER=10.231.0.2:11811 TERRAIN_DDS_PARTICIPANT_PROFILE=terrain_participant_wifi)
  for _ in 1 2 3; do
    value=$("${run[@]}" "$T" status --wait 2.2 --json 2> /dev/null | python3 -c "
import json, sys
values = [h['counters'].get('$name', 0) for h in json.load(sys.stdin) if h['service'] == '$service']
print(max(values) if values else -1)" || echo -1)
    [ "$value" != "-1" ] && break
  done
  [ "$value" = "-1" ] && value=0
  echo "$value"
}
# settle NS: waits until the octree integrated every frame and labels/tiles stopped changing.
# Stops a `terrain latency` probe (pid, name). The probe is a measurement, not the system
# under test: when it has died before (Fast DDS 2.9.1 can abort a reader of a keyed, fragmented
# topic over the lossy link: README, "Fault tolerance"), that is reported and the run's latency
# is recorded as missing; the map and plan comparison still decides.
stop_probe() {
  local pid=$1 name=$2
  if kill -TERM "$pid" 2> /dev/null; then
    wait "$pid" || true
  else
    local rc=0
    wait "$pid" || rc=$?
    echo "WARNING: the $name latency probe had exited (status $rc) before the end: $(tail -n 1 "$WORK/latency_$name.log")"
  fi
}

settle() {
  # Bounded in seconds (not polls: a poll takes longer on a loaded machine), so that the test
  # fails with the services' logs well before ctest's timeout.
  local ns=$1 n=0 prev="" now stable=0 deadline=$((SECONDS + SETTLE_S))
  while [ $SECONDS -lt $deadline ]; do
    n=$(counter "$ns" terrain-octree frames_integrated)
    [ "$n" -ge "$FRAMES" ] && break
  done
  [ "$n" -ge "$FRAMES" ] || fail "the octree integrated $n of $FRAMES frames in $SETTLE_S s"
  deadline=$((SECONDS + SETTLE_S))
  while [ $SECONDS -lt $deadline ]; do
    now="$(counter "$ns" terrain-classifier label_batches_published) $(counter "$ns" terrain-grid tiles_published) $(counter "$ns" terrain-octree voxel_columns_published)"
    if [ "$now" = "$prev" ]; then stable=$((stable + 1)); else stable=0; fi
    prev=$now
    [ $stable -ge 2 ] && return 0
  done
  fail "labels and tiles did not settle in $SETTLE_S s (last counters: $now)"
}
# plan NS OUT: a plan request from the dataset's start to its goal.
plan() {
  local ns=$1 out=$2 run=()
  [ -n "$ns" ] && run=(ip netns exec "$ns" env ROS_DISCOVERY_SERVER=10.231.0.2:11811 TERRAIN_DDS_PARTICIPANT_PROFILE=terrain_participant_wifi)
  read -r SX SY SYAW GX GY GYAW < <(python3 -c "
import json; g = json.load(open('$WORK/dataset/gt/grid.json')); print(*g['start'], *g['goal'])")
  "${run[@]}" "$T" request --id sys --start "$SX,$SY,$SYAW" --goal "$GX,$GY,$GYAW" --timeout 120 --out "$out" \
    > "$out.log" 2>&1 || fail "plan request failed: $(tail -3 "$out.log")"
}
stop() {  # stop PID: SIGTERM to a launcher and wait for it (it stops its services) at most 90 s
  kill -TERM "$1"
  local deadline=$((SECONDS + 90))
  while kill -0 "$1" 2> /dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.5; done
  kill -0 "$1" 2> /dev/null && fail "launcher $1 did not stop within 90 s of SIGTERM"
  wait "$1" || fail "launcher $1 did not stop cleanly"
}

step "dataset (campus 6 m x 6 m, covering start and goal) and model"
"$T" sim --scene campus --seed 5 --size-x 6 --size-y 6 --out "$WORK/dataset" > "$WORK/sim.log" 2>&1
FRAMES=$(ls "$WORK/dataset/rgb" | wc -l)
echo "$FRAMES frames"
"$T" map --dataset "$WORK/dataset" --out "$WORK/training_map" > "$WORK/map.log" 2>&1
"$T" train --maps "$WORK/training_map" --out "$WORK/model" --trees 20 --seed 3 --progress-period 0 > "$WORK/train.log" 2>&1
# --rate 2 (4 frames/s): below what the robot's octree integrates with free space on when the
# machine is loaded (6.9 frames/s in IntegrateFrame with two builds beside it); at --rate 4 its
# 32-frame buffer overflowed there and 1 to 5 of the 74 frames were dropped.
COMMON=(--bin-dir "$BIN" --set DATASET="$WORK/dataset" --set MODEL="$WORK/model" --set FOXGLOVE_PORT=0
        --set "INGEST_ARGS=--dataset $WORK/dataset --rate 2 --min-subscribers 2")

step "single machine (domain $TERRAIN_DDS_DOMAIN)"
"$T" latency --json --period 0 --tiles-only > "$WORK/latency_single.json" 2> "$WORK/latency_single.log" &
PIDS+=($!); LAT_SINGLE=$!
"$LAUNCH" --launch "$ROOT/deploy/launch/single_host.json" --state-dir "$WORK/single" "${COMMON[@]}" \
  > "$WORK/single_launch.log" 2>&1 &
PIDS+=($!); SINGLE=$!
settle ""
stop_probe $LAT_SINGLE single
plan "" "$WORK/plan_single.json"
stop $SINGLE
"$T" digest --octree "$WORK/single/octree" --grid "$WORK/single/grid/grid_snapshot.pb" --json > "$WORK/single_digest.json"
cat "$WORK/single_digest.json"

step "network namespaces $NS_R (10.231.0.1) and $NS_W (10.231.0.2), link delay $DELAY_MS ms, loss $LOSS"
ip netns add "$NS_R"
ip netns add "$NS_W"
for ns in "$NS_R" "$NS_W"; do ip -n "$ns" link set lo up; done
# The link: tests/system/link_emulator.py (user-space netem: constant delay, seeded Bernoulli loss),
# because kernels without sch_netem (this CI's) cannot do `tc qdisc ... netem`.
python3 "$ROOT/tests/system/link_emulator.py" --ns-a "$NS_R" --addr-a 10.231.0.1/24 --ns-b "$NS_W" \
  --addr-b 10.231.0.2/24 --delay-ms "$DELAY_MS" --loss "$LOSS" --seed 1 --stats "$WORK/link.json" \
  > "$WORK/link.log" 2>&1 &
PIDS+=($!); LINK=$!
for _ in $(seq 1 50); do grep -q "LINK UP" "$WORK/link.log" 2> /dev/null && break; sleep 0.1; done
grep -q "LINK UP" "$WORK/link.log" || fail "link emulator: $(cat "$WORK/link.log")"
DEV_R=tlink_a

step "workstation: Discovery Server, classifier, grid, planner"
ip netns exec "$NS_W" "$LAUNCH" --launch "$ROOT/deploy/launch/workstation.json" --state-dir "$WORK/workstation" \
  "${COMMON[@]}" --set WORKSTATION_IP=10.231.0.2 > "$WORK/workstation_launch.log" 2>&1 &
PIDS+=($!); WS=$!
ip netns exec "$NS_W" env ROS_DISCOVERY_SERVER=10.231.0.2:11811 TERRAIN_DDS_PARTICIPANT_PROFILE=terrain_participant_wifi \
  "$T" latency --json --period 0 --tiles-only > "$WORK/latency_split.json" 2> "$WORK/latency_split.log" &
PIDS+=($!); LAT_SPLIT=$!
sleep 2
step "robot: octree, pose bridge, ingest"
rx0=$(ip netns exec "$NS_R" cat /sys/class/net/$DEV_R/statistics/rx_bytes)
tx0=$(ip netns exec "$NS_R" cat /sys/class/net/$DEV_R/statistics/tx_bytes)
t0=$(date +%s.%N)
ip netns exec "$NS_R" "$LAUNCH" --launch "$ROOT/deploy/launch/robot.json" --state-dir "$WORK/robot" \
  "${COMMON[@]}" --set WORKSTATION_IP=10.231.0.2 > "$WORK/robot_launch.log" 2>&1 &
PIDS+=($!); ROBOT=$!
if [ "$CUT_S" != 0 ]; then
  # Cut once the workstation holds part of the map (a third of the frames integrated).
  deadline=$((SECONDS + SETTLE_S))
  until [ "$(counter "$NS_W" terrain-octree frames_integrated)" -ge $((FRAMES / 3)) ]; do
    [ $SECONDS -lt $deadline ] || fail "the workstation saw fewer than $((FRAMES / 3)) frames integrated in $SETTLE_S s"
  done
  step "link cut for $CUT_S s"
  kill -USR1 $LINK
  sleep "$CUT_S"
  kill -USR1 $LINK
  grep -E "LINK (CUT|RESTORED)" "$WORK/link.log"
fi
settle "$NS_W"
t1=$(date +%s.%N)
stop_probe $LAT_SPLIT split
tx1=$(ip netns exec "$NS_R" cat /sys/class/net/$DEV_R/statistics/tx_bytes)
rx1=$(ip netns exec "$NS_R" cat /sys/class/net/$DEV_R/statistics/rx_bytes)
plan "$NS_W" "$WORK/plan_split.json"
dropped=$(counter "$NS_W" terrain-octree frames_dropped_buffer_full)
stop $ROBOT
stop $WS
kill -TERM $LINK; wait $LINK || true
"$T" digest --octree "$WORK/robot/octree" --grid "$WORK/workstation/grid/grid_snapshot.pb" --json > "$WORK/split_digest.json"
cat "$WORK/split_digest.json"

step "comparison"
python3 - "$WORK" "$t0" "$t1" "$tx0" "$tx1" "$rx0" "$rx1" "$dropped" "$DELAY_MS" "$LOSS" << 'EOF'
import json, sys
work, t0, t1, tx0, tx1, rx0, rx1, dropped, delay, loss = sys.argv[1:]
single = json.load(open(f"{work}/single_digest.json"))
split = json.load(open(f"{work}/split_digest.json"))
ps = json.load(open(f"{work}/plan_single.json"))
pw = json.load(open(f"{work}/plan_split.json"))
def latency(name):
    # The probe's JSON, or why there is none (it died: see stop_probe).
    try:
        return json.load(open(f"{work}/latency_{name}.json"))
    except (OSError, ValueError):
        log = open(f"{work}/latency_{name}.log").read().strip().splitlines()
        return {"missing": "the probe ended without its JSON", "last_log_line": log[-1] if log else ""}

seconds = float(t1) - float(t0)
up = int(tx1) - int(tx0)
down = int(rx1) - int(rx0)
report = {
    "link": f"delay {delay} ms, loss {loss}", "link_stats": json.load(open(f"{work}/link.json")),
    "link_cut_s": round(json.load(open(f"{work}/link.json"))["cut_seconds"], 1),
    "octree_equal": single["octree"]["digest"] == split["octree"]["digest"],
    "grid_equal": single["grid"]["digest"] == split["grid"]["digest"],
    "plan_equal": ps["status"] == pw["status"] and ps["path"] == pw["path"],
    "plan_status": pw["status"], "plan_length_m": pw.get("length_m"),
    "known_cells": split["grid"]["known_cells"], "frames_dropped": int(dropped),
    "mapping_s": round(seconds, 1),
    "robot_to_workstation_bytes": up, "workstation_to_robot_bytes": down,
    "robot_to_workstation_mbit_s": round(up * 8 / seconds / 1e6, 3),
    "frame_to_tile_latency_single_ms": latency("single"),
    "frame_to_tile_latency_split_ms": latency("split"),
}
print(json.dumps(report))
problems = [k for k in ("octree_equal", "grid_equal", "plan_equal") if not report[k]]
if pw["status"] != "ok":
    problems.append("plan status " + str(pw["status"]))
if report["frames_dropped"]:
    problems.append("frames dropped")
if up <= 0:
    problems.append("no robot -> workstation traffic on the link")
if problems:
    print("FAIL: " + ", ".join(problems))
    sys.exit(1)
print("PASS: the split run over the lossy link" + (f" (cut for {report['link_cut_s']} s)" if report["link_cut_s"] else "")
      + " built the single-machine map and plan")
EOF
