#!/usr/bin/env python3
"""Soak benchmark: the pipeline at a fixed frame rate for a long time, with the
resident memory (VmRSS) of every service sampled, to show that memory does not grow beyond
the map's own.

    tests/bench/soak.py [--build-dir build] [--minutes 10] [--fps 30] [--out soak.json]

Six services as separate processes on one DDS domain (199 unless --domain): terrain-ingest
loops over a small simulator walk (campus, 6 m x 6 m) at --fps on the live best-effort QoS,
terrain-pose-bridge, terrain-octree (refuse_frames_not_newer off: the loop repeats stamps),
terrain-classifier, terrain-grid, terrain-planner (a plan request every --plan-period s). The
map stops growing after the first loop: the same walk is observed again and again, so any
growth after the warm-up is the services' own. Prints one JSON object (also written to --out):
per service RSS at the end of the warm-up (--warmup s), at the end, its maximum and the growth
in between, plus the frames published / integrated / dropped and the plans answered.
Exit code 1 when a service died during the soak.
"""
import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time

SERVICES = ["terrain-octree", "terrain-classifier", "terrain-grid", "terrain-planner", "terrain-pose-bridge",
            "terrain-ingest"]


def rss_mb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def status(terrain, domain):
    """{service: counters} of the latest heartbeats on the domain."""
    out = subprocess.run([terrain, "status", "--domain", str(domain), "--wait", "2.5", "--json"],
                         capture_output=True, text=True, timeout=60).stdout
    try:
        return {h["service"]: h for h in json.loads(out)}
    except ValueError:
        return {}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    p.add_argument("--build-dir", default=os.path.join(root, "build"))
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--warmup", type=float, default=60.0, help="seconds before the first RSS reference")
    p.add_argument("--sample-period", type=float, default=5.0, help="seconds between RSS samples")
    p.add_argument("--plan-period", type=float, default=60.0)
    p.add_argument("--domain", type=int, default=199)
    p.add_argument("--work", default="/tmp/terrain_soak")
    p.add_argument("--out", default="")
    args = p.parse_args()
    bin_dir = os.path.join(os.path.abspath(args.build_dir), "bin")
    terrain = os.path.join(bin_dir, "terrain")
    work = args.work
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(os.path.join(work, "logs"))

    def tool(*argv):
        subprocess.run([terrain, *argv], check=True, capture_output=True, timeout=1800)

    print("soak: dataset and model", file=sys.stderr, flush=True)
    tool("sim", "--scene", "campus", "--seed", "5", "--size-x", "6", "--size-y", "6", "--out", f"{work}/dataset")
    tool("map", "--dataset", f"{work}/dataset", "--out", f"{work}/training_map")
    tool("train", "--maps", f"{work}/training_map", "--out", f"{work}/model", "--trees", "20", "--seed", "3",
         "--progress-period", "0")
    with open(f"{work}/dataset/gt/grid.json") as f:
        task = json.load(f)  # the walk's planning task: start and goal poses
    start_pose = ",".join(str(v) for v in task["start"])
    goal_pose = ",".join(str(v) for v in task["goal"])
    config = os.path.join(root, "deploy", "config")
    with open(os.path.join(config, "octree.pbtxt")) as f:
        octree_config = f.read().replace("pair_timeout_s: 2.0", "pair_timeout_s: 2.0\n  refuse_frames_not_newer: false")
    if "refuse_frames_not_newer" not in octree_config:
        raise SystemExit("soak: deploy/config/octree.pbtxt has no 'pair_timeout_s: 2.0' line to extend")
    with open(f"{work}/octree.pbtxt", "w") as f:
        f.write(octree_config)
    d = ["--domain", str(args.domain)]
    commands = {
        "terrain-octree": [f"{bin_dir}/terrain-octree", *d, "--config", f"{work}/octree.pbtxt"],
        "terrain-classifier": [f"{bin_dir}/terrain-classifier", *d, "--model", f"{work}/model"],
        "terrain-grid": [f"{bin_dir}/terrain-grid", *d],
        "terrain-planner": [f"{bin_dir}/terrain-planner", *d],
        "terrain-pose-bridge": [f"{bin_dir}/terrain-pose-bridge", *d, "--groundtruth", f"{work}/dataset"],
        "terrain-ingest": [f"{bin_dir}/terrain-ingest", *d, "--dataset", f"{work}/dataset", "--loop", "--fps",
                           str(args.fps), "--min-subscribers", "2"],
    }
    procs = {}
    for name in SERVICES:
        log = open(f"{work}/logs/{name}.log", "w")
        procs[name] = subprocess.Popen(commands[name], stdout=log, stderr=subprocess.STDOUT)
        if name == "terrain-pose-bridge":
            time.sleep(2.0)  # services up before the frames start
    print(f"soak: {args.minutes} min at {args.fps} frames/s, RSS every {args.sample_period} s", file=sys.stderr,
          flush=True)
    samples = {name: [] for name in SERVICES}
    start = time.monotonic()
    end = start + args.minutes * 60.0
    next_plan = start + args.warmup
    plans = {"sent": 0, "ok": 0}
    died = []
    while time.monotonic() < end and not died:
        t = time.monotonic() - start
        for name, proc in procs.items():
            if proc.poll() is not None:
                died.append(f"{name} exited with {proc.returncode} after {t:.0f} s")
                continue
            samples[name].append((round(t, 1), rss_mb(proc.pid)))
        if time.monotonic() >= next_plan:
            next_plan += args.plan_period
            plans["sent"] += 1
            r = subprocess.run([terrain, "request", *d, "--id", f"soak{plans['sent']}", "--start", start_pose,
                                "--goal", goal_pose, "--coarse-only", "--timeout", "60",
                                "--out", f"{work}/plan.json"], capture_output=True, text=True)
            plans["ok"] += 1 if r.returncode == 0 else 0
        if int(t) % 60 < args.sample_period:
            print(f"soak: {t:.0f} s, octree RSS {samples['terrain-octree'][-1][1]:.0f} MB", file=sys.stderr,
                  flush=True)
        time.sleep(max(0.0, args.sample_period - (time.monotonic() - start - t)))
    heartbeats = status(terrain, args.domain)
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    for proc in procs.values():
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()

    def counter(service, name):
        return heartbeats.get(service, {}).get("counters", {}).get(name, 0)

    report = {"minutes": args.minutes, "fps_offered": args.fps, "warmup_s": args.warmup, "services": {}}
    for name, series in samples.items():
        values = [(t, v) for t, v in series if v is not None]
        after = [v for t, v in values if t >= args.warmup] or [v for _, v in values]
        if not after:
            continue
        per_minute = {}
        for t, v in values:
            per_minute[int(t // 60)] = v  # the last sample of every minute
        report["services"][name] = {"rss_start_mb": round(after[0], 1), "rss_end_mb": round(after[-1], 1),
                                    "rss_max_mb": round(max(after), 1),
                                    "growth_mb": round(after[-1] - after[0], 1),
                                    "rss_by_minute_mb": [round(per_minute[m], 1) for m in sorted(per_minute)]}
    elapsed = report["minutes"] * 60.0
    report["frames_received_by_octree"] = counter("terrain-octree", "frames_received")
    report["frames_integrated"] = counter("terrain-octree", "frames_integrated")
    report["frames_dropped_buffer_full"] = counter("terrain-octree", "frames_dropped_buffer_full")
    report["integrated_fps"] = round(report["frames_integrated"] / elapsed, 1)
    report["plans"] = plans
    report["died"] = died
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    return 1 if died else 0


if __name__ == "__main__":
    sys.exit(main())
