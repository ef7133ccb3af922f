#!/usr/bin/env python3
"""The bus's CPU per delivered message: moosdb-lite beside the C++ MOOSDB, in one run.

Both DBs run as their own processes on loopback. For every topology (publishers -> subscribers,
rate per publisher) `moos-bench --server-pid` drives one DB and then the other, alternating over
the repeats so that the machine's load bears on both alike; moos-bench reads the DB's user and
system CPU time from /proc/PID/stat from its first publication to the end of its drain and
divides by the messages delivered.

    python3 scripts/bus-cpu.py --moosdb /path/to/MOOSDB [--also NAME=/path/to/moosdb-lite]
                               [--repeats 3] [--duration 4] [--json F]

The C++ MOOSDB is built from public source outside this repository (themoos/core-moos); with no
--moosdb the script looks for MOOSDB on PATH. Prints a table (median of the repeats, the range
in brackets) and the ratio C++ / ours; --also adds another build of moosdb-lite (an earlier
commit, say) to the same run; --json writes every run.
"""

import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (publishers, subscribers, messages/s per publisher): each delivers 500 000 messages a second
TOPOLOGIES = [(1, 1, 500_000), (1, 10, 50_000), (10, 10, 5_000), (1, 1, 20_000)]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port, proc, seconds=10):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if proc.poll() is not None:
            sys.exit(f"the DB on port {port} stopped at once (exit {proc.returncode})")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    sys.exit(f"nothing listens on port {port} after {seconds} s")


def start_db(argv, port, log):
    p = subprocess.Popen(
        argv + [f"--moos_port={port}"], stdout=log, stderr=subprocess.STDOUT, cwd=tempfile.gettempdir()
    )
    wait_port(port, p)
    return p


def bench(exe, port, pid, n, m, rate, duration, prefix):
    out = subprocess.run(
        [
            exe, "--moos_host", "127.0.0.1", "--moos_port", str(port), "--server-pid", str(pid),
            "-n", str(n), "-m", str(m), "--rate", str(rate), "--duration", str(duration),
            "--size", "64", "--prefix", prefix,
        ],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--moosdb", default=shutil.which("MOOSDB"), help="the C++ MOOSDB")
    ap.add_argument("--bin-dir", default=os.path.join(ROOT, "target", "release"),
                    help="where moosdb-lite and moos-bench are (cargo build --release)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--only", default=None, help="run only N:M:RATE")
    ap.add_argument("--also", action="append", default=[], metavar="NAME=PATH",
                    help="another moosdb-lite build to measure in the same run")
    ap.add_argument("--json", default=None, help="write every run here")
    a = ap.parse_args()
    if not a.moosdb or not os.access(a.moosdb, os.X_OK):
        sys.exit("no C++ MOOSDB: pass --moosdb /path/to/MOOSDB (built from themoos/core-moos)")
    lite = os.path.join(a.bin_dir, "moosdb-lite")
    exe = os.path.join(a.bin_dir, "moos-bench")
    for f in (lite, exe):
        if not os.access(f, os.X_OK):
            sys.exit(f"missing {f}: cargo build --release -p moos-lite")
    tops = TOPOLOGIES
    if a.only:
        n, m, r = a.only.split(":")
        tops = [(int(n), int(m), float(r))]

    log = open(os.path.join(tempfile.gettempdir(), "bus-cpu-dbs.log"), "w")
    exes = {"moosdb-lite": lite, "MOOSDB": a.moosdb}
    for extra in a.also:
        name, _, path = extra.partition("=")
        if not name or not os.access(path, os.X_OK):
            sys.exit(f"--also {extra}: want NAME=PATH to an executable")
        exes[name] = path
    names = list(exes)
    ports = {db: free_port() for db in names}
    procs = {db: start_db([exes[db]], ports[db], log) for db in names}
    runs = []
    try:
        for n, m, rate in tops:
            for rep in range(a.repeats):
                order = names if rep % 2 == 0 else names[::-1]
                for db in order:
                    r = bench(exe, ports[db], procs[db].pid, n, m, rate, a.duration, f"b{len(runs)}")
                    cpu = r["server_cpu"]
                    row = {
                        "db": db, "publishers": n, "subscribers": m, "rate": rate, "repeat": rep,
                        "delivered_per_s": r["delivered_per_s"], "lost": r["lost"],
                        "us_per_msg": cpu["us_per_delivered"], "user_s": cpu["user_s"],
                        "system_s": cpu["system_s"], "p50_ms": r["latency_ms"]["p50"],
                        "p99_ms": r["latency_ms"]["p99"], "rss_peak_kb": r["server_rss_kb"]["peak"],
                    }
                    runs.append(row)
                    print(f"  {db:16s} {n}->{m} at {rate:.0f}/s: {row['delivered_per_s']:9.0f} msg/s, "
                          f"{row['us_per_msg']:.3f} us/msg, lost {row['lost']}", file=sys.stderr)
    finally:
        for p in procs.values():
            p.terminate()
        for p in procs.values():
            p.wait(timeout=10)

    def fmt(vals, digits):
        med = statistics.median(vals)
        return f"{med:.{digits}f} ({min(vals):.{digits}f}–{max(vals):.{digits}f})"

    print("| topology | rate per publisher | DB | delivered msg/s | CPU µs per message | lost | p50 / p99 ms | C++ ÷ this |")
    print("|---|---:|---|---:|---:|---:|---|---:|")
    for n, m, rate in tops:
        sel = {db: [x for x in runs if x["db"] == db and (x["publishers"], x["subscribers"], x["rate"]) == (n, m, rate)]
               for db in names}
        med = {db: statistics.median(x["us_per_msg"] for x in sel[db]) for db in sel}
        for db in names:
            xs = sel[db]
            ratio = f"{med['MOOSDB'] / med[db]:.2f}×" if db != "MOOSDB" else ""
            print(f"| {n} → {m} | {rate:,.0f}/s | {db} | {statistics.median(x['delivered_per_s'] for x in xs):,.0f} | "
                  f"{fmt([x['us_per_msg'] for x in xs], 3)} | {sum(x['lost'] for x in xs)} | "
                  f"{statistics.median(x['p50_ms'] for x in xs):.2f} / {statistics.median(x['p99_ms'] for x in xs):.2f} | {ratio} |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(runs, f, indent=1)


if __name__ == "__main__":
    main()
