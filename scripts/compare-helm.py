#!/usr/bin/env python3
"""Runs guidances on the same generated fields on the bus (moosdb-lite, uSimAUV) and prints
their table: pGuideDCF (yaw-rate commands, or DESIRED_HEADING through uSimAUV's heading loop)
and, with --ivp-bin, MOOS-IvP's pHelmIvP (BHV_Waypoint + BHV_AvoidObstacleV24 through
pObstacleMgr, every obstacle given in advance).

Not a CI test: the helm needs MOOS-IvP built from its public source (moos-ivp/moos-ivp):
    ./build-moos.sh -m --with-proj=off && ./build-ivp.sh --nogui
then
    python3 scripts/compare-helm.py --count 100 --ivp-bin ~/moos-ivp/ivp/bin

Each run is measured on uSimAUV's trajectory file (the simulated truth): arrival time from
the first motion to the way-point's 1 m capture circle, least clearance to the obstacles, and
the vehicle's total |change of yaw rate| per metre, and how far the current carried the vehicle
toward the way-point before its first motion (a guidance that starts later gets a longer head
start, which the arrival time does not see). With --current, each arrival is also set
against the least time to the way-point from rest in that current held steady (dcf-sim field
--current: no run in a steady current can beat it; a varying one, --current-sigma, can a little,
and so can a run the current carried toward the way-point before its first motion).
docs/guidance.md gives the figures.
Python 3 standard library only.
"""

import argparse
import json
import math
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ivp_blocks import avoid_obstacle_block

ROOT = Path(__file__).resolve().parent.parent

GUIDANCES = {
    "dcf": "pGuideDCF, yaw-rate commands (DESIRED_YAWRATE)",
    "dcf-heading": "pGuideDCF, DESIRED_HEADING through uSimAUV's heading loop",
    "dcf-paper": "pGuideDCF with the paper's profile (eqs 6-21 as published), yaw-rate commands",
    "dcf-map": "pGuideDCF, yaw-rate commands, given every obstacle in advance as the helm is (given_obstacle, "
               "the same polygons), planning its route through them",
    "dcf-heading-map": "pGuideDCF, DESIRED_HEADING, given every obstacle in advance, planning its route",
    "helm": "pHelmIvP (BHV_Waypoint + BHV_AvoidObstacleV24, pObstacleMgr), DESIRED_HEADING",
}


def floats(n):
    def parse(text):
        v = tuple(float(x) for x in text.split(","))
        if len(v) != n:
            raise argparse.ArgumentTypeError(f"{n} comma-separated numbers, got {text!r}")
        return v
    return parse


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def circle_polygon(x, y, r, n=16):
    """A regular n-gon around the circle (its edges touch it), as pObstacleMgr takes polygons."""
    R = r / math.cos(math.pi / n)
    return [(x + R * math.cos(2 * math.pi * k / n), y + R * math.sin(2 * math.pi * k / n)) for k in range(n)]


def disturbance_lines(args, field):
    """uSimAUV's keys for the water, the navigation and the sonar asked for (none: perfect)."""
    e, n = args.current
    pos, hdg = args.nav_noise
    r, miss, false = args.sonar_noise
    keys = {"current_east": e, "current_north": n, "current_sigma": args.current_sigma,
            "position_sigma": pos, "heading_sigma_deg": hdg, "sonar_range_sigma": r,
            "sonar_miss_prob": miss, "sonar_false_rate": false}
    lines = [f"  {k} = {v}" for k, v in keys.items() if v]
    if lines:
        # each field its own draws, the same for every guidance
        lines.append(f"  disturbance_seed = {args.seed * 1000003 + field}")
    return "".join(l + "\n" for l in lines)


def sim_block(f, heading_control, disturbance=""):
    sx, sy = f["start"]
    return f"""ProcessConfig = uSimAUV
{{
  AppTick         = 20
  start_pos       = x={sx}, y={sy}, heading={f['heading_deg']}, speed=0
  sample_time     = 0.1
  obstacle_file   = obstacles.txt
  sonar_range     = 10
  sonar_period    = 0.2
  occlusion       = cover
  heading_control = {'true' if heading_control else 'false'}
  heading_gain    = 1.0
  trajectory_file = trajectory.csv
{disturbance}}}
"""


def header(port, warp, apps):
    runs = "\n".join(f"  Run = {a} @ NewConsole = false ~ {a}" for a in apps)
    return f"""ServerHost   = localhost
ServerPort   = {port}
Community    = auv1
MOOSTimeWarp = {warp}
LatOrigin    = 43.825300
LongOrigin   = -70.330400

ProcessConfig = ANTLER
{{
  MSBetweenLaunches = 100
  Run = MOOSDB @ NewConsole = false
{runs}
}}
"""


def given_lines(f):
    """Every obstacle of the field as given_obstacle lines: circles as the 16-gons around them."""
    lines = []
    for k, o in enumerate(f["obstacles"]):
        pts = circle_polygon(*o["circle"]) if "circle" in o else o["polygon"]
        s = ":".join(f"{x:.3f},{y:.3f}" for x, y in pts)
        lines.append(f"  given_obstacle = pts={{{s}}},label=ob_{k}")
    return lines


def dcf_mission(f, port, warp, heading, disturbance="", profile="robust", given=False):
    gx, gy = f["goal"]
    given_text = "".join(l + "\n" for l in given_lines(f)) if given else ""
    return (
        header(port, warp, ["uSimAUV", "pGuideDCF"])
        + sim_block(f, heading, disturbance)
        + f"""
ProcessConfig = pGuideDCF
{{
  AppTick           = 10
  waypoints         = pts={{{gx},{gy}}}
  profile           = {profile}
  active_at_start   = true
  resume            = false
  capture_radius    = 1.0
  sensor_range      = 10
  heading_loop_gain = 1.0
{given_text}}}
"""
    )


def helm_mission(f, port, warp, disturbance="", speed=1.5):
    given = "\n".join(given_lines(f))
    return (
        header(port, warp, ["uSimAUV", "pObstacleMgr", "pHelmIvP"])
        + sim_block(f, True, disturbance)
        + f"""
ProcessConfig = pHelmIvP
{{
  AppTick   = 4
  CommsTick = 4
  behaviors = helm.bhv
  verbose   = false
  domain    = course:0:359:360
  domain    = speed:0:{2 * speed:.4f}:21
}}

ProcessConfig = pObstacleMgr
{{
  AppTick   = 4
  CommsTick = 4
  point_var = TRACKED_FEATURE
  post_view_polys = false
  given_max_duration = 1000
{given}
}}
"""
    )


def helm_behaviors(f, speed=1.5):
    gx, gy = f["goal"]
    return f"""initialize DEPLOY = true
initialize MOOS_MANUAL_OVERRIDE = false
initialize ARRIVED = false

Behavior = BHV_Waypoint
{{
  name      = waypt
  pwt       = 100
  condition = DEPLOY = true
  endflag   = ARRIVED = true
  speed     = {speed:.4f}
  capture_radius = 1
  slip_radius    = 1
  points    = {gx},{gy}
}}

{avoid_obstacle_block(10)}
"""


def measure(csv_path, goal, capture=1.0):
    """Arrival time (first motion to the capture circle), least clearance, yaw-rate change per
    metre, path length; None for the time when the way-point was not reached."""
    rows = []
    with open(csv_path) as fh:
        head = fh.readline().strip().split(",")
        ix = {k: i for i, k in enumerate(head)}
        for line in fh:
            p = line.strip().split(",")
            if len(p) < len(head):
                continue
            rows.append([float(p[ix[k]]) for k in ("t", "x", "y", "speed", "yaw_rate_deg_s", "clearance")])
    t0 = next((r[0] for r in rows if r[3] > 0.05), None)
    # how far the current carried the vehicle toward the way-point before its first motion (the
    # time starts there): a head start that a guidance starting later gets more of
    drift = None
    if rows and t0 is not None:
        first = next(r for r in rows if r[0] >= t0)
        to = (goal[0] - rows[0][1], goal[1] - rows[0][2])
        n = math.hypot(*to) or 1.0
        drift = ((first[1] - rows[0][1]) * to[0] + (first[2] - rows[0][2]) * to[1]) / n
    t_arrive, clear, yaw_change, length = None, math.inf, 0.0, 0.0
    prev, sign, weaves = None, 0, 0
    for r in rows:
        clear = min(clear, r[5])
        if prev is not None:
            length += math.hypot(r[1] - prev[1], r[2] - prev[2])
            yaw_change += abs(r[4] - prev[4])
        prev = r
        # the vehicle's yaw rate changing sign, beyond a 1 deg/s dead band: one weave
        if abs(r[4]) > 1.0:
            s = 1 if r[4] > 0 else -1
            if sign and s != sign:
                weaves += 1
            sign = s
        if math.hypot(r[1] - goal[0], r[2] - goal[1]) <= capture:
            t_arrive = r[0]
            break
    return {
        "t_reach": None if t_arrive is None or t0 is None else t_arrive - t0,
        "min_clearance": clear,
        "yaw_change_per_m": yaw_change / max(length, 1e-9),
        "path_length": length,
        "yaw_sign_changes": weaves,
        "start_drift": drift,
    }


def run_one(args, guidance, i, f, run_dir):
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "obstacles.txt").write_text(f["obstacle_file"])
    port = free_port()
    water = disturbance_lines(args, i)
    if guidance == "helm":
        (run_dir / "helm.bhv").write_text(helm_behaviors(f, args.helm_speed))
        text, until = helm_mission(f, port, args.warp, water, args.helm_speed), "ARRIVED=true"
    else:
        profile = "paper" if guidance == "dcf-paper" else "robust"
        heading = guidance in ("dcf-heading", "dcf-heading-map")
        text = dcf_mission(f, port, args.warp, heading, water, profile, guidance.endswith("-map"))
        until = "DCF_COMPLETE=true"
    mission = run_dir / "mission.moos"
    mission.write_text(text)
    traj = run_dir / "trajectory.csv"
    if traj.exists():
        traj.unlink()
    env = dict(os.environ)
    if args.ivp_bin:
        env["PATH"] = f"{args.ivp_bin}:{env['PATH']}"
    cmd = [str(args.bin_dir / "moos-launch"), str(mission), "--bin-dir", str(args.bin_dir),
           "--until", until, "--timeout", str(args.timeout)]
    with open(run_dir / "launch.log", "w") as log:
        subprocess.run(cmd, cwd=run_dir, env=env, stdout=log, stderr=subprocess.STDOUT)
    if not traj.exists():
        return {"error": f"no trajectory: see {run_dir / 'launch.log'}"}
    return measure(traj, f["goal"])


def summarise(results, lower_bounds, current_bounds=None):
    """Per guidance: success, collisions, clearance; arrival times over the fields every
    guidance reached (every pass)."""
    names = list(results)
    fields = sorted({i for g in names for i in results[g]})

    def ok(r):
        return r.get("t_reach") is not None and r["min_clearance"] >= 0

    both = [i for i in fields if all(i in results[g] and all(ok(r) for r in results[g][i]) for g in names)]
    # every guidance reached it cleanly at least once: each one's mean over its clean runs
    once = [i for i in fields if all(any(ok(r) for r in results[g].get(i, [])) for g in names)]
    table = []
    for g in names:
        runs = [r for i in fields for r in results[g].get(i, [])]
        reached = sum(1 for r in runs if ok(r))
        collided = sum(1 for r in runs if r.get("min_clearance", 1) < 0)
        t_both = [statistics.mean(r["t_reach"] for r in results[g][i]) for i in both]
        t_once = [statistics.mean(r["t_reach"] for r in results[g][i] if ok(r)) for i in once]
        ratio = [statistics.mean(r["t_reach"] for r in results[g][i]) / lower_bounds[i]
                 for i in both if lower_bounds.get(i)]
        current_bounds = current_bounds or {}
        ratio_c = [statistics.mean(r["t_reach"] for r in results[g][i]) / current_bounds[i]
                   for i in both if current_bounds.get(i)]
        table.append({
            "guidance": g,
            "runs": len(runs),
            "reached": reached,
            "collided": collided,
            "median_min_clearance": statistics.median(r["min_clearance"] for r in runs) if runs else None,
            "least_clearance": min((r["min_clearance"] for r in runs), default=None),
            "fields_all_reached": len(both),
            "mean_t_reach_on_those": statistics.mean(t_both) if t_both else None,
            "fields_each_reached_once": len(once),
            "mean_t_reach_on_clean_runs_of_those": statistics.mean(t_once) if t_once else None,
            "mean_t_over_lower_bound": statistics.mean(ratio) if ratio else None,
            "mean_t_over_current_bound": statistics.mean(ratio_c) if ratio_c else None,
            "mean_yaw_change_per_m": statistics.mean(r["yaw_change_per_m"] for r in runs if ok(r)) if reached else None,
            "mean_yaw_sign_changes": statistics.mean(r["yaw_sign_changes"] for r in runs if ok(r)) if reached else None,
            "mean_start_drift": statistics.mean(d) if (d := [r["start_drift"] for r in runs if r.get("start_drift") is not None]) else None,
        })
    return table


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=100, help="fields 0..COUNT-1 (default 100)")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--family", choices=["classic", "dense"], default="classic")
    ap.add_argument("--passes", type=int, default=2, help="runs of each field (the helm varies with timing)")
    ap.add_argument("--guidance", default=None,
                    help="comma-separated: " + ", ".join(GUIDANCES) + " (default: dcf,dcf-heading and, with --ivp-bin, helm)")
    ap.add_argument("--warp", type=float, default=10, help="MOOSTimeWarp (default 10)")
    ap.add_argument("--timeout", type=float, default=200, help="MOOS seconds a run may take (default 200)")
    ap.add_argument("--ivp-bin", type=Path, default=None, help="MOOS-IvP's bin directory (pHelmIvP, pObstacleMgr)")
    ap.add_argument("--helm-speed", type=float, default=3.0 * 0.514444,
                    help="BHV_Waypoint's speed [m/s] (default: uSimAUV's max_speed, 3 kt = 1.543 m/s, the speed "
                         "limit pGuideDCF drives at; the helm's speed domain is 0 to twice this in 21 points, so "
                         "that it is one of them)")
    ap.add_argument("--bin-dir", type=Path, default=ROOT / "target" / "release")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "compare")
    ap.add_argument("--current", type=floats(2), default=(0.0, 0.0), metavar="EAST,NORTH",
                    help="a water current in uSimAUV [m/s], e.g. 0.2,0")
    ap.add_argument("--current-sigma", type=float, default=0.0, help="its slow variation per axis [m/s]")
    ap.add_argument("--nav-noise", type=floats(2), default=(0.0, 0.0), metavar="METRES,DEGREES",
                    help="navigation noise on NAV_X/NAV_Y and NAV_HEADING, e.g. 0.3,1")
    ap.add_argument("--sonar-noise", type=floats(3), default=(0.0, 0.0, 0.0), metavar="METRES,PROB,RATE",
                    help="sonar range sigma, miss probability, false contacts per second (pGuideDCF only: "
                         "the helm is given every obstacle)")
    args = ap.parse_args()
    guidances = args.guidance.split(",") if args.guidance else ["dcf", "dcf-heading"] + (["helm"] if args.ivp_bin else [])
    for g in guidances:
        if g not in GUIDANCES:
            ap.error(f"unknown guidance {g!r} (known: {', '.join(GUIDANCES)})")
        if g == "helm" and not args.ivp_bin:
            ap.error("--guidance helm needs --ivp-bin (MOOS-IvP's bin directory)")
    if args.ivp_bin and not (args.ivp_bin / "pHelmIvP").exists():
        ap.error(f"no pHelmIvP in {args.ivp_bin}")
    for exe in ("moos-launch", "moosdb-lite", "uSimAUV", "pGuideDCF", "dcf-sim"):
        if not (args.bin_dir / exe).exists():
            ap.error(f"no {exe} in {args.bin_dir}: run cargo build --release --workspace --bins")

    fields_dir = args.out / "fields"
    current = [] if tuple(args.current) == (0.0, 0.0) else ["--current", f"{args.current[0]},{args.current[1]}"]
    subprocess.run([str(args.bin_dir / "dcf-sim"), "field", "--family", args.family, "--seed", str(args.seed),
                    "--count", str(args.count), "--out", str(fields_dir)] + current, check=True)
    fields = {}
    for i in range(args.count):
        name = f"{args.family}-{i}"
        f = json.loads((fields_dir / f"{name}.json").read_text())
        if not f["solvable"]:
            continue
        f["obstacle_file"] = (fields_dir / f"{name}.txt").read_text()
        fields[i] = f
    print(f"{len(fields)} of {args.count} {args.family} fields (seed {args.seed}) solvable at margin + 0.5 m; "
          f"{len(guidances)} guidances x {args.passes} passes at MOOSTimeWarp {args.warp}", file=sys.stderr)
    results = {g: {} for g in guidances}
    total = len(fields) * len(guidances) * args.passes
    done, started = 0, time.time()
    jsonl = args.out / "runs.jsonl"
    args.out.mkdir(parents=True, exist_ok=True)
    with open(jsonl, "w") as out:
        for p in range(args.passes):
            for i, f in fields.items():
                for g in guidances:
                    r = run_one(args, g, i, f, args.out / g / f"{args.family}-{i}-pass{p}")
                    done += 1
                    if "error" in r:
                        print(f"field {i} {g}: {r['error']}", file=sys.stderr)
                        continue
                    results[g].setdefault(i, []).append(r)
                    out.write(json.dumps({"field": i, "guidance": g, "pass": p, **r}) + "\n")
                    out.flush()
                    eta = (time.time() - started) / done * (total - done)
                    t = "not reached" if r["t_reach"] is None else f"{r['t_reach']:.1f} s"
                    print(f"[{done}/{total}, {eta / 60:.0f} min left] field {i} {g}: {t}, "
                          f"clearance {r['min_clearance']:.2f} m", file=sys.stderr)
    lbs = {i: f["t_lower_bound"] for i, f in fields.items()}
    cbs = {i: f.get("t_current_bound") for i, f in fields.items()}
    table = summarise(results, lbs, cbs)
    (args.out / "summary.json").write_text(json.dumps(table, indent=2) + "\n")
    water = "; ".join(l.strip() for l in disturbance_lines(args, 0).splitlines() if "seed" not in l)
    print(f"\n{args.family} fields 0..{args.count - 1} of seed {args.seed}, {args.passes} passes each; "
          f"times over the fields every guidance reached on every pass, and over its clean runs of the "
          f"fields every guidance reached at least once; "
          f"{'uSimAUV disturbed: ' + water if water else 'no disturbance'}\n")
    print("| guidance | reached | collisions | median least clearance | least clearance | mean arrival time | mean arrival time, clean runs | t / t_lower_bound | t / current bound | yaw-rate change per m | yaw-rate sign changes | drift before the first motion |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    fmt = lambda x, f="{:.2f}": "–" if x is None else f.format(x)
    for row in table:
        print(f"| {row['guidance']} | {row['reached']}/{row['runs']} | {row['collided']} | "
              f"{fmt(row['median_min_clearance'])} m | {fmt(row['least_clearance'])} m | "
              f"{fmt(row['mean_t_reach_on_those'], '{:.1f}')} s ({row['fields_all_reached']} fields) | "
              f"{fmt(row['mean_t_reach_on_clean_runs_of_those'], '{:.1f}')} s ({row['fields_each_reached_once']} fields) | "
              f"{fmt(row['mean_t_over_lower_bound'], '{:.3f}')} | {fmt(row['mean_t_over_current_bound'], '{:.3f}')} | "
              f"{fmt(row['mean_yaw_change_per_m'])} °/s | "
              f"{fmt(row['mean_yaw_sign_changes'], '{:.1f}')} | {fmt(row['mean_start_drift'])} m |")
    print(f"\nruns: {jsonl}; summary: {args.out / 'summary.json'}")


if __name__ == "__main__":
    main()
