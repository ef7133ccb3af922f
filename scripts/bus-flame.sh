#!/usr/bin/env bash
# A flame graph of moosdb-lite delivering 1 -> 1 at 500 000 messages a second (moos-bench on
# loopback): perf (Debian's linux-perf) samples the DB's threads with DWARF call graphs, inferno
# folds and draws them.
#
#   bash scripts/bus-flame.sh [OUT.svg] [TITLE]
#
# Needs perf (apt-get install linux-perf) and inferno (cargo install inferno), and the release
# binaries (cargo build --release -p moos-lite).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/bus-flame.svg}
title=${2:-"moosdb-lite, 1 -> 1 at 500 000 msg/s"}
bin=target/release
for t in perf inferno-collapse-perf inferno-flamegraph; do
    command -v "$t" >/dev/null || { echo "missing $t (perf: apt-get install linux-perf; inferno: cargo install inferno)" >&2; exit 1; }
done
[ -x "$bin/moosdb-lite" ] && [ -x "$bin/moos-bench" ] || { echo "build first: cargo build --release -p moos-lite" >&2; exit 1; }
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
work=$(mktemp -d)
"$bin/moosdb-lite" --moos_port="$port" >"$work/db.log" 2>&1 &
db=$!
trap 'kill $db 2>/dev/null || true; rm -rf "$work"' EXIT
sleep 0.5
# one second of samples from the middle of a 4 s run
( sleep 1.5; perf record -q -F 2000 --call-graph dwarf,16384 -p "$db" -o "$work/perf.data" -- sleep 1 >/dev/null 2>&1 ) &
rec=$!
"$bin/moos-bench" --moos_host 127.0.0.1 --moos_port "$port" --server-pid "$db" -n 1 -m 1 \
    --rate 500000 --duration 4 >"$work/bench.json"
wait "$rec"
folded=${out%.svg}.folded
perf script -i "$work/perf.data" 2>/dev/null | inferno-collapse-perf >"$folded"
inferno-flamegraph --title "$title" --width 1600 <"$folded" >"$out"
python3 - "$work/bench.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
c = d["server_cpu"]
print(f"delivered {d['delivered_per_s']:.0f} msg/s, lost {d['lost']}, "
      f"{c['us_per_delivered']:.3f} us of DB CPU per message (user {c['user_s']:.2f} s, system {c['system_s']:.2f} s)")
PY
echo "flame graph: $out (stacks: $folded)"
