#!/usr/bin/env python3
"""The whole stack's footprint on the vehicle's mission at MOOSTimeWarp 1, beside MOOS-IvP's C++
stack doing the same job, in one run on this machine.

Ours: mission/hil.moos with the vehicle's configuration (config/iver2/), through moos-launch:
moosdb-lite, pLogMCAP, pSafetyEnvelope, iIver2 (over a pty to the simulated front seat),
pGuideDCF, and uSimAUV as the sonar. The C++ stack, on its own MOOSDB port, through pAntler:
MOOSDB, pLogger (every variable), uSimMarineV22, pMarinePIDV22, pNodeReporter and pHelmIvP
with BHV_Waypoint on the same route at 3 m (BHV_ConstantDepth), BHV_OpRegion on the same
region and BHV_MaxDepth. Both run at once, so they share the machine as they would share it.

For each process, from /proc over a window of the run: CPU % of one core (utime + stime over
the window) and the peak resident set (VmHWM). Then the totals, the binary sizes, and the time
from the launch to the first DESIRED_HEADING (and, for ours, to the first $OMS on the line).
The stacks' counts are of the processes the comparison names: ours without the simulated front
seat (the vehicle) and uSimAUV (the simulated sonar), theirs with uSimMarineV22 (its vehicle).
Both are also given with every process.

Not a CI test: the C++ stack is built from public source outside the repository. Our programs
are the build the package ships:
    cargo build --profile vehicle --workspace --bins
    python3 scripts/footprint-stack.py --ivp-bin ~/moos-ivp/bin [--window 40] [--out DIR]
Prints a Markdown table and writes footprint.json to --out. Python 3 standard library only.
"""

import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ivp_blocks import marine_pid_block

ROOT = Path(__file__).resolve().parent.parent
TICKS = os.sysconf("SC_CLK_TCK")
OURS_COUNTED = ["moosdb-lite", "pLogMCAP", "pSafetyEnvelope", "iIver2", "pGuideDCF"]
IVP_COUNTED = ["MOOSDB", "pLogger", "uSimMarineV22", "pMarinePIDV22", "pNodeReporter", "pHelmIvP"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sample(pid):
    """(cpu seconds, VmHWM kB) of a process, or None if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    f = stat[stat.rfind(")") + 2:].split()
    cpu = (int(f[11]) + int(f[12])) / TICKS
    hwm = next((int(l.split()[1]) for l in status.splitlines() if l.startswith("VmHWM:")), 0)
    return cpu, hwm


def children(pid):
    """{name: pid} of a process's children (by their command's first word's file name)."""
    out = {}
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            st = (p / "stat").read_text()
            ppid = int(st[st.rfind(")") + 2:].split()[1])
            if ppid != pid:
                continue
            cmd = (p / "cmdline").read_bytes().split(b"\0")
            out[Path(cmd[0].decode()).name] = int(p.name)
        except (OSError, ValueError, IndexError):
            continue
    return out


def set_define(text, name, value):
    out, hit = [], False
    for l in text.splitlines():
        m = re.match(r"define:\s*(\w+)\s*=", l)
        if m and m.group(1) == name:
            out.append(f"define: {name} = {value}")
            hit = True
        else:
            out.append(l)
    assert hit, name
    return "\n".join(out) + "\n"


def set_key(text, key, value):
    return re.sub(rf"(?m)^(\s*){key}\s*=.*$", lambda m: f"{m.group(1)}{key} = {value}", text)


def ours_mission(d, port):
    text = (ROOT / "mission" / "hil.moos").read_text()
    text = set_key(text, "ServerPort", str(port))
    text = set_key(text, "MOOSTimeWarp", "1")
    text = set_define(text, "IVER_PORT", str(d / "ttyIver2"))
    text = set_define(text, "LOG_DIR", str(d))
    text = text.replace('#include "../config/iver2/', f'#include "{ROOT}/config/iver2/')
    text = set_key(text, "obstacle_file", str(ROOT / "mission" / "bench_obstacles.txt"))
    text = set_key(text, "trajectory_file", str(d / "trajectory.csv"))
    p = d / "ours.moos"
    p.write_text(text)
    return p


def ivp_mission(d, port):
    region = "pts={-30,-40:120,-40:120,40:-30,40}"
    (d / "helm.bhv").write_text(f"""initialize DEPLOY = true
initialize MOOS_MANUAL_OVERRIDE = false

Behavior = BHV_Waypoint
{{
  name      = route
  pwt       = 100
  condition = DEPLOY = true
  endflag   = DEPLOY = false
  speed     = 1.5433
  capture_radius = 1.0
  points    = pts={{40,8:80,0}}
}}

Behavior = BHV_ConstantDepth
{{
  name      = depth
  pwt       = 100
  condition = DEPLOY = true
  duration  = no-time-limit
  depth     = 3
}}

Behavior = BHV_MaxDepth
{{
  name      = maxdepth
  pwt       = 200
  condition = DEPLOY = true
  duration  = no-time-limit
  max_depth = 20
  tolerance = 1
}}

Behavior = BHV_OpRegion
{{
  name      = opregion
  pwt       = 100
  condition = DEPLOY = true
  polygon   = {region}
  max_depth = 22
  max_time  = 600
}}
""")
    p = d / "ivp.moos"
    p.write_text(f"""ServerHost   = localhost
ServerPort   = {port}
Community    = ivp1
MOOSTimeWarp = 1
LatOrigin    = 43.825300
LongOrigin   = -70.330400

ProcessConfig = ANTLER
{{
  MSBetweenLaunches = 100
  Run = MOOSDB        @ NewConsole = false
  Run = pLogger       @ NewConsole = false
  Run = uSimMarineV22 @ NewConsole = false
  Run = pMarinePIDV22 @ NewConsole = false
  Run = pNodeReporter @ NewConsole = false
  Run = pHelmIvP      @ NewConsole = false
}}

ProcessConfig = pLogger
{{
  AppTick   = 10
  CommsTick = 10
  File      = ivp_log
  PATH      = {d}
  AsyncLog  = true
  FileTimeStamp = false
  WildCardLogging = true
}}

ProcessConfig = uSimMarineV22
{{
  AppTick   = 20
  CommsTick = 20
  start_pos = x=0, y=0, speed=0, heading=90, depth=0
  default_water_depth = 15
  prefix    = NAV
}}

{marine_pid_block(0.5)}

ProcessConfig = pNodeReporter
{{
  AppTick     = 2
  CommsTick   = 2
  vessel_type = UUV
}}

ProcessConfig = pHelmIvP
{{
  AppTick   = 10
  CommsTick = 10
  behaviors = helm.bhv
  domain    = course:0:359:360
  domain    = speed:0:3:31
  domain    = depth:0:30:301
}}
""")
    return p


def stripped_mb(exe):
    """The size of an executable as the package ships it (debug info stripped, symbols kept)."""
    if not exe.exists():
        return None
    if shutil.which("strip") is None:
        return exe.stat().st_size / 1e6
    with tempfile.NamedTemporaryFile() as t:
        subprocess.run(["strip", "--strip-debug", "-o", t.name, str(exe)], check=True)
        return Path(t.name).stat().st_size / 1e6


def wait_port(port, limit=15.0):
    end = time.time() + limit
    while time.time() < end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return True
        except OSError:
            time.sleep(0.05)
    return False


def first_time_mcap(bin_dir, log, key, prefix=None):
    """MOOS time of the first message `key` (whose value starts with `prefix`) in an MCAP log:
    at MOOSTimeWarp 1, Unix seconds."""
    out = subprocess.run([str(bin_dir / "moos-mcap"), "cat", "--json", "--var", key, str(log)],
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        r = json.loads(line)
        if prefix is None or str(r["value"]).startswith(prefix):
            return r["time"]
    return None


def first_time_alog(alog, key):
    """Unix seconds of the first `key` in a pLogger .alog (its LOGSTART plus the line's time)."""
    start = None
    with open(alog, errors="replace") as f:
        for line in f:
            if line.startswith("%% LOGSTART"):
                start = float(line.split()[2])
            elif not line.startswith("%") and start is not None:
                w = line.split(maxsplit=3)
                if len(w) >= 2 and w[1] == key:
                    return start + float(w[0])
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ivp-bin", type=Path, required=True, help="MOOS-IvP's bin directory")
    ap.add_argument("--bin-dir", type=Path, default=ROOT / "target" / "vehicle",
                    help="our programs (default target/vehicle: the build the package ships)")
    ap.add_argument("--window", type=float, default=40.0, help="wall seconds measured (default 40)")
    ap.add_argument("--settle", type=float, default=5.0, help="wall seconds after the launches before the window")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "footprint")
    args = ap.parse_args()
    for exe in ["moos-launch", "moosdb-lite", "pLogMCAP", "pSafetyEnvelope", "iIver2", "pGuideDCF",
                "iver2-frontseat", "uSimAUV", "moos-mcap"]:
        if not (args.bin_dir / exe).exists():
            ap.error(f"no {exe} in {args.bin_dir}: cargo build --profile vehicle --workspace --bins")
    for exe in ["pAntler"] + IVP_COUNTED:
        if not (args.ivp_bin / exe).exists():
            ap.error(f"no {exe} in {args.ivp_bin}")
    args.out.mkdir(parents=True, exist_ok=True)
    d = Path(tempfile.mkdtemp(prefix="footprint-"))
    p_ours, p_ivp = free_port(), free_port()
    m_ours, m_ivp = ours_mission(d, p_ours), ivp_mission(d, p_ivp)
    env = dict(os.environ, PATH=f"{args.ivp_bin}:{os.environ['PATH']}")
    logs = open(d / "launch.log", "w")
    t_ours = time.time()
    ours = subprocess.Popen([str(args.bin_dir / "moos-launch"), str(m_ours), "--bin-dir", str(args.bin_dir)],
                            cwd=d, stdout=logs, stderr=subprocess.STDOUT, start_new_session=True)
    t_ivp = time.time()
    ivp = subprocess.Popen([str(args.ivp_bin / "pAntler"), str(m_ivp)], cwd=d, env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        if not (wait_port(p_ours) and wait_port(p_ivp)):
            sys.exit("a MOOSDB did not listen")
        time.sleep(args.settle)
        procs = {("ours", n): p for n, p in children(ours.pid).items()}
        procs.update({("ivp", n): p for n, p in children(ivp.pid).items()})
        s0 = {k: sample(p) for k, p in procs.items()}
        w0 = time.time()
        time.sleep(args.window)
        wall = time.time() - w0
        s1 = {k: sample(p) for k, p in procs.items()}
    finally:
        for p in (ours, ivp):
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        for p in (ours, ivp):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
    rows = []
    for (side, name), pid in sorted(procs.items()):
        a, b = s0.get((side, name)), s1.get((side, name))
        if not a or not b:
            rows.append({"side": side, "process": name, "error": "exited during the window"})
            continue
        exe = (args.bin_dir if side == "ours" else args.ivp_bin) / name
        rows.append({"side": side, "process": name, "cpu_pct": 100 * (b[0] - a[0]) / wall,
                     "peak_rss_mb": b[1] / 1024, "binary_mb": stripped_mb(exe)})

    def total(side, names=None):
        r = [x for x in rows if x["side"] == side and "cpu_pct" in x and (names is None or x["process"] in names)]
        return {"cpu_pct": sum(x["cpu_pct"] for x in r), "peak_rss_mb": sum(x["peak_rss_mb"] for x in r),
                "processes": [x["process"] for x in r]}

    # the time to the first command
    mcap = sorted(d.glob("*.mcap"))
    ours_first = first_time_mcap(args.bin_dir, mcap[0], "DESIRED_HEADING") if mcap else None
    ours_oms = first_time_mcap(args.bin_dir, mcap[0], "IVER_RAW_OUT", "$OMS") if mcap else None
    alog = d / "ivp_log" / "ivp_log.alog"
    ivp_first = first_time_alog(alog, "DESIRED_HEADING") if alog.exists() else None
    first = {
        "ours_desired_heading_s": (ours_first - t_ours) if ours_first is not None else None,
        "ours_first_oms_s": (ours_oms - t_ours) if ours_oms is not None else None,
        "ivp_desired_heading_s": (ivp_first - t_ivp) if ivp_first else None,
    }
    doc = {"window_s": wall, "rows": rows,
           "ours_counted": total("ours", OURS_COUNTED), "ivp_counted": total("ivp", IVP_COUNTED),
           "ours_all": total("ours"), "ivp_all": total("ivp"), "first_command": first,
           "machine": os.uname().machine, "cpus": os.cpu_count()}
    oc, ic = doc["ours_counted"], doc["ivp_counted"]
    doc["ratio_cpu"] = oc["cpu_pct"] / ic["cpu_pct"] if ic["cpu_pct"] else None
    doc["ratio_rss"] = oc["peak_rss_mb"] / ic["peak_rss_mb"] if ic["peak_rss_mb"] else None
    (args.out / "footprint.json").write_text(json.dumps(doc, indent=2) + "\n")
    print(f"| stack | process | CPU % of a core | peak RSS (MB) | binary, debug info stripped (MB) |")
    print("|---|---|---:|---:|---:|")
    for r in rows:
        if "cpu_pct" in r:
            b = f"{r['binary_mb']:.1f}" if r["binary_mb"] else "–"
            print(f"| {r['side']} | {r['process']} | {r['cpu_pct']:.2f} | {r['peak_rss_mb']:.1f} | {b} |")
        else:
            print(f"| {r['side']} | {r['process']} | {r['error']} | | |")
    for label, t in [("ours, counted", oc), ("MOOS-IvP, counted", ic), ("ours, all", doc["ours_all"]),
                     ("MOOS-IvP, all", doc["ivp_all"])]:
        print(f"| **{label}** | {', '.join(t['processes'])} | **{t['cpu_pct']:.2f}** | **{t['peak_rss_mb']:.1f}** | |")
    print()
    print(f"ours / MOOS-IvP (counted): CPU {doc['ratio_cpu']:.2f}x, peak RSS {doc['ratio_rss']:.2f}x, "
          f"over {wall:.1f} s of a run at MOOSTimeWarp 1")
    print("first command after the launch: " + ", ".join(
        f"{k} {v:.2f} s" if v is not None else f"{k} –" for k, v in first.items()))
    print(f"footprint.json in {args.out}; the run's folder {d}")


if __name__ == "__main__":
    main()
