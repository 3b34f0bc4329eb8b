#!/usr/bin/env bash
# The paper's Table 1 on the simulator's ground-truth rasters: for campus, park and plaza, the
# full plan (A* + guided 24-D RRT) with method A (semantic weights preferring pavement/asphalt),
# B (geometry only) and C (preferring grass); prints a Markdown table.
#   tests/bench/table1.sh [BUILD_DIR] [SEED]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
BUILD=${1:-build}
SEED=${2:-1}
T="$BUILD/bin/terrain"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for scene in campus park plaza; do
  "$T" sim --scene $scene --seed "$SEED" --frames 1 --out "$WORK/$scene" > /dev/null 2>&1
  for m in A B C; do
    args=()
    [ $m = B ] && args+=(--geometric-only)
    [ $m = C ] && args+=(--weights deploy/config/weights/prefer_grass.pbtxt)
    "$T" plan --grid "$WORK/$scene/gt" "${args[@]}" --out "$WORK/${scene}_$m.json" --log-level warn || true
  done
done
python3 - "$WORK" <<'PY'
import json, sys
work = sys.argv[1]
scenes = ["campus", "park", "plaza"]
rows = [("Length [m]", lambda j: f"{j['length_m']:.2f}"),
        ("Planning time [s]", lambda j: f"{j['planning_time_s']:.2f}"),
        ("Sph. var. ω", lambda j: f"{j['mean_spherical_variance']:.1e}"),
        ("P(grass)", lambda j: f"{j['class_probability']['grass']:.2f}"),
        ("P(pavement)", lambda j: f"{j['class_probability']['pavement']:.2f}"),
        ("P(asphalt)", lambda j: f"{j['class_probability']['asphalt']:.2f}"),
        ("States", lambda j: str(len(j.get('states', [])))),
        ("Status", lambda j: j['status'])]
plans = {(s, m): json.load(open(f"{work}/{s}_{m}.json")) for s in scenes for m in "ABC"}
print("| Method | " + " | ".join(f"{s} {m}" for s in scenes for m in "ABC") + " |")
print("|---" * 10 + "|")
for name, f in rows:
    print(f"| {name} | " + " | ".join(f(plans[(s, m)]) for s in scenes for m in "ABC") + " |")
for s in scenes:
    a, b = plans[(s, "A")], plans[(s, "B")]
    if a["status"] == b["status"] == "ok":
        print(f"\n{s}: A is {100 * (a['length_m'] / b['length_m'] - 1):+.1f} % longer than B", end="")
print()
PY
