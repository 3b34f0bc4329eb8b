#!/usr/bin/env bash
# Full plans (A* + guided 24-D RRT, method A) on the campus, park and plaza ground-truth rasters
# over several seeds: success rate, planning time and metres planned per second, as JSON; every
# plan goes through the independent plan checker (terrain-plan-check, "checked_ok"). The same
# statistics on the maps the system builds (octree -> RT+CRF -> grid) are part of
# tests/bench/table1.sh, which builds those maps (minutes per scene, so fewer seeds).
#   tests/bench/guided_scenes.sh [BUILD_DIR] [SEEDS]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
BUILD=${1:-build}
SEEDS=${2:-20}
T="$BUILD/bin/terrain"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for scene in campus park plaza; do
  for seed in $(seq 1 "$SEEDS"); do
    "$T" sim --scene $scene --seed "$seed" --frames 1 --out "$WORK/${scene}_$seed" > /dev/null 2>&1
    "$T" plan --grid "$WORK/${scene}_$seed/gt" --out "$WORK/${scene}_$seed.json" --log-level error || true
    [ -f "$WORK/${scene}_$seed.json" ] && "$BUILD/bin/terrain-plan-check" --grid "$WORK/${scene}_$seed/gt" \
      --plan "$WORK/${scene}_$seed.json" --json > "$WORK/${scene}_$seed.check" 2> /dev/null || true
    rm -rf "$WORK/${scene}_$seed"
  done
done
python3 - "$WORK" "$SEEDS" <<'PY'
import glob, json, statistics, sys
work, seeds = sys.argv[1], int(sys.argv[2])
out = {}
for scene in ("campus", "park", "plaza"):
    files = sorted(glob.glob(f"{work}/{scene}_*.json"))
    plans = [json.load(open(f)) for f in files]
    ok = [p for p in plans if p["status"] == "ok"]
    def checked_ok(f):
        try:
            return bool(json.load(open(f[:-len(".json")] + ".check")).get("ok"))
        except (OSError, ValueError):
            return False
    checked = sum(checked_ok(f) for f, p in zip(files, plans) if p["status"] == "ok")
    times = [p["planning_time_s"] for p in ok]
    out[scene] = {"seeds": seeds, "success": len(ok), "success_rate": len(ok) / max(1, len(plans)),
                  "checked_ok": checked,
                  "mean_time_s": statistics.mean(times) if times else None,
                  "max_time_s": max(times) if times else None,
                  "mean_length_m": statistics.mean(p["length_m"] for p in ok) if ok else None,
                  "metres_per_second": sum(p["length_m"] for p in ok) / sum(times) if times else None,
                  "failures": sorted({p["message"] for p in plans if p["status"] != "ok"})}
print(json.dumps(out, indent=2))
PY
