#!/usr/bin/env bash
# The paper's Table 1 on the maps the system builds: for campus, park and plaza over several
# seeds, the simulator's frames are mapped (`terrain map`, the octree library terrain-octree
# runs), classified (`terrain classify`: RT + CRF, the classifier library terrain-classifier
# runs, every block of the map), gridded (`terrain grid`, terrain-grid's library), and the full
# plan (A* + guided 24-D RRT) is made with method A (semantic weights preferring
# pavement/asphalt), B (geometry only: no class enters cost or rejection) and C (preferring
# grass). Every plan goes through the independent plan checker (terrain-plan-check). The same
# plans on the simulator's ground-truth rasters form the second table, for comparison. With
# --services SCENE:SEED one more scene goes through the six services over DDS
# (deploy/run-demo.sh) and its plans are listed apart.
#
#   tests/bench/table1.sh [--build DIR] [--model DIR] [--scenes "campus park plaza"]
#                         [--seeds "101 102 103 104 105"] [--size M] [--services SCENE:SEED]
#                         [--out DIR] [--jobs N]
# Prints Markdown tables and writes OUT/table1.json (every plan's figures) and OUT/*/ (maps,
# grids, plans, checker reports). Maps already in OUT are reused (only classification, grid
# and plans are redone), so an interrupted run or a run with another model starts from them. A model is trained on seeds 1-6 of the three presets when
# --model is not given and BUILD/models/table1 holds none.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
BUILD=build
MODEL=""
SCENES="campus park plaza"
SEEDS="101 102 103 104 105"
SIZE=""
SERVICES=""
OUT=""
JOBS=1
while [ $# -gt 0 ]; do
  case "$1" in
    --build) BUILD=$2; shift 2 ;;
    --model) MODEL=$2; shift 2 ;;
    --scenes) SCENES=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --size) SIZE=$2; shift 2 ;;
    --services) SERVICES=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --jobs) JOBS=$2; shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "table1: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
T="$BUILD/bin/terrain"
CHECK="$BUILD/bin/terrain-plan-check"
for tool in "$T" "$CHECK"; do
  [ -x "$tool" ] || { echo "table1: $tool is missing (build the project first)" >&2; exit 1; }
done
[ -n "$OUT" ] || OUT=$(mktemp -d /tmp/table1.XXXXXX)
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
SIZE_ARGS=()
[ -n "$SIZE" ] && SIZE_ARGS=(--size-x "$SIZE" --size-y "$SIZE")
log() { echo "[table1 $(date +%H:%M:%S)] $*" >&2; }

if [ -z "$MODEL" ]; then
  MODEL="$BUILD/models/table1"
  if [ ! -f "$MODEL/model.json" ]; then
    log "training a model on seeds 1-6 of campus, park and plaza (10 m x 10 m) -> $MODEL"
    maps=()
    for s in campus park plaza; do
      for n in 1 2 3 4 5 6; do
        d="$BUILD/models/table1_training/${s}_$n"
        if [ ! -f "$d/map/blocks.pb" ]; then
          "$T" sim --scene $s --seed $n --size-x 10 --size-y 10 --out "$d/ds" --log-level warn
          "$T" map --dataset "$d/ds" --out "$d/map" --log-level warn > /dev/null
          rm -rf "$d/ds"
        fi
        maps+=("$d/map")
      done
    done
    "$T" train --maps "${maps[@]}" --out "$MODEL" --progress-period 60 > "$OUT/train.log" 2>&1
  fi
fi

# One scene: sim -> map -> classify -> grid, plans A/B/C on the system grid and on the ground
# truth, the checker on each plan.
run_scene() {
  local scene=$1 seed=$2 dir="$OUT/${1}_$2"
  mkdir -p "$dir"
  {
    # A map already built in OUT (an earlier or an interrupted run) is reused: mapping is the
    # long part, and classification, grid and plans are redone from it.
    if [ ! -f "$dir/map/blocks.pb" ] || [ ! -f "$dir/ds/gt/grid.json" ]; then
      "$T" sim --scene "$scene" --seed "$seed" "${SIZE_ARGS[@]}" --out "$dir/ds" --log-level warn
      "$T" map --dataset "$dir/ds" --out "$dir/map" --log-level warn
      rm -rf "$dir/ds/rgb" "$dir/ds/depth" "$dir/ds/labels"
    fi
    "$T" classify --map "$dir/map" --model "$MODEL" --log-level warn
    "$T" grid --map "$dir/map" --out "$dir/grid" --log-level warn
  } > "$dir/pipeline.log" 2>&1 || { log "$scene $seed: pipeline FAILED (see $dir/pipeline.log)"; return 0; }
  read -r sx sy syaw gx gy gyaw < <(python3 -c "
import json; g=json.load(open('$dir/ds/gt/grid.json')); print(*g['start'], *g['goal'])")
  for source in system truth; do
    local grid="$dir/grid"
    [ $source = truth ] && grid="$dir/ds/gt"
    for m in A B C; do
      local args=()
      [ $m = B ] && args+=(--geometric-only)
      [ $m = C ] && args+=(--weights deploy/config/weights/prefer_grass.pbtxt)
      "$T" plan --grid "$grid" --start "$sx,$sy,$syaw" --goal "$gx,$gy,$gyaw" "${args[@]}" \
        --out "$dir/${source}_$m.json" --log-level warn > "$dir/${source}_$m.log" 2>&1 || true
      if [ -f "$dir/${source}_$m.json" ]; then
        "$CHECK" --grid "$grid" --plan "$dir/${source}_$m.json" --json > "$dir/${source}_$m.check.json" 2> /dev/null || true
      fi
    done
  done
  "$T" compare --grid "$dir/grid" --truth "$dir/ds/gt" --json > "$dir/compare.json" 2> /dev/null || true
  log "$scene $seed done"
}

pids=()
for scene in $SCENES; do
  for seed in $SEEDS; do
    run_scene "$scene" "$seed" &
    pids+=($!)
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do sleep 1; done
  done
done
wait

if [ -n "$SERVICES" ]; then
  scene=${SERVICES%%:*}
  seed=${SERVICES##*:}
  log "$scene $seed through the six services over DDS (deploy/run-demo.sh)"
  dir="$OUT/services_${scene}_$seed"
  demo_args=(--scene "$scene" --seed "$seed" --out "$dir" --model "$MODEL")  # the tables' model
  [ -n "$SIZE" ] && demo_args+=(--size "$SIZE")
  BUILD_DIR="$BUILD" deploy/run-demo.sh "${demo_args[@]}" > "$OUT/services.log" 2>&1 || log "run-demo FAILED (see $OUT/services.log)"
  for m in A B C; do
    [ -f "$dir/plan_$m.json" ] && "$CHECK" --grid "$dir/grid" --plan "$dir/plan_$m.json" --json \
      > "$dir/plan_$m.check.json" 2> /dev/null || true
  done
fi

python3 - "$OUT" "$SCENES" "$SEEDS" "$SERVICES" <<'PY'
import json, os, statistics, sys
out, scenes, seeds, services = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4]

def load(path):
    try:
        return json.load(open(path))
    except (OSError, ValueError):
        return None

def plan_record(plan_path, check_path):
    p = load(plan_path)
    if p is None:
        return {"status": "missing"}
    c = load(check_path)
    cp = p.get("class_probability", {})
    return {"status": p["status"], "length_m": p.get("length_m"), "time_s": p.get("planning_time_s"),
            "omega": p.get("mean_spherical_variance"), "p_grass": cp.get("grass", 0.0),
            "p_pavement": cp.get("pavement", 0.0), "p_asphalt": cp.get("asphalt", 0.0),
            "states": len(p.get("states", [])),
            "checked": c is not None, "check_ok": bool(c and c.get("ok")),
            "check_errors": (c or {}).get("errors", [])[:3]}

records = {}
for source in ("system", "truth"):
    for s in scenes:
        for n in seeds:
            for m in "ABC":
                records[f"{source}/{s}/{n}/{m}"] = plan_record(f"{out}/{s}_{n}/{source}_{m}.json",
                                                              f"{out}/{s}_{n}/{source}_{m}.check.json")
if services:
    s, n = services.split(":")
    for m in "ABC":
        records[f"services/{s}/{n}/{m}"] = plan_record(f"{out}/services_{s}_{n}/plan_{m}.json",
                                                      f"{out}/services_{s}_{n}/plan_{m}.check.json")
json.dump(records, open(f"{out}/table1.json", "w"), indent=1)

def mean(values):
    values = [v for v in values if v is not None]
    return statistics.mean(values) if values else float("nan")

def table(source, title):
    print(f"\n### {title}\n")
    print("| Method | " + " | ".join(f"{s} {m}" for s in scenes for m in "ABC") + " |")
    print("|---" * (1 + 3 * len(scenes)) + "|")
    rows = [("Length [m]", "length_m", "{:.2f}"), ("Planning time [s]", "time_s", "{:.2f}"),
            ("Sph. var. ω", "omega", "{:.1e}"), ("P(grass)", "p_grass", "{:.2f}"),
            ("P(pavement)", "p_pavement", "{:.2f}"), ("P(asphalt)", "p_asphalt", "{:.2f}")]
    for name, key, fmt in rows:
        cells = []
        for s in scenes:
            for m in "ABC":
                ok = [records[f"{source}/{s}/{n}/{m}"] for n in seeds if records[f"{source}/{s}/{n}/{m}"]["status"] == "ok"]
                cells.append(fmt.format(mean(r[key] for r in ok)) if ok else "-")
        print(f"| {name} | " + " | ".join(cells) + " |")
    cells = []
    for s in scenes:
        for m in "ABC":
            rs = [records[f"{source}/{s}/{n}/{m}"] for n in seeds]
            cells.append(f"{sum(r['status'] == 'ok' for r in rs)}/{len(rs)} ok, {sum(r['check_ok'] for r in rs)} checked ok")
    print("| Plans | " + " | ".join(cells) + " |")
    print()
    for s in scenes:
        ratios = []
        for n in seeds:
            a, b = records[f"{source}/{s}/{n}/A"], records[f"{source}/{s}/{n}/B"]
            if a["status"] == b["status"] == "ok":
                ratios.append(a["length_m"] / b["length_m"] - 1)
        if ratios:
            print(f"- {s}: A longer than B by {100 * mean(ratios):+.1f} % on average over {len(ratios)} seeds "
                  f"(per seed: {', '.join(f'{100 * r:+.1f}' for r in ratios)} %)")
    bad = [(k, r["check_errors"]) for k, r in records.items() if k.startswith(source + "/") and r["status"] == "ok" and not r["check_ok"]]
    print(f"- plans the checker rejected: {len(bad)}" + "".join(f"\n  - {k}: {e}" for k, e in bad))
    # The guided-scenes statistics (tests/bench/guided_scenes.sh) over these plans: success,
    # planning time, metres planned per second, all three methods pooled.
    print("\n| scene | plans ok | mean / max planning time | mean length | metres planned per second |")
    print("|---|---|---|---|---|")
    for s in scenes:
        rs = [records[f"{source}/{s}/{n}/{m}"] for n in seeds for m in "ABC"]
        ok = [r for r in rs if r["status"] == "ok"]
        if not ok:
            print(f"| {s} | 0/{len(rs)} | - | - | - |")
            continue
        times = [r["time_s"] for r in ok]
        lengths = [r["length_m"] for r in ok]
        print(f"| {s} | {len(ok)}/{len(rs)} | {mean(times):.2f} s / {max(times):.2f} s | {mean(lengths):.1f} m | "
              f"{sum(lengths) / sum(times):.1f} m/s |")

print(f"## Table 1 (seeds {' '.join(seeds)}; mean over the ok plans of each column)")
table("system", "On the maps the system builds (simulator frames -> octree -> RT+CRF -> grid)")
table("truth", "On the simulator's ground-truth rasters (no classifier involved), for comparison")
if services:
    s, n = services.split(":")
    print(f"\n### {s} seed {n} through the six services over DDS (deploy/run-demo.sh)\n")
    for m in "ABC":
        r = records[f"services/{s}/{n}/{m}"]
        if r["status"] == "missing":
            print(f"- {m}: missing")
            continue
        print(f"- {m}: {r['status']}, {r['length_m']:.2f} m, {r['time_s']:.2f} s, P(grass) {r['p_grass']:.2f}, "
              f"P(pavement) {r['p_pavement']:.2f}, checker {'ok' if r['check_ok'] else 'REJECTED ' + str(r['check_errors'])}")
PY
