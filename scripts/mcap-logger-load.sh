#!/usr/bin/env bash
# pLogMCAP under moos-bench load: moosdb-lite, pLogMCAP and moos-bench (release builds) on
# one machine; prints the bench's JSON, what the log holds, and the CPU seconds the DB and the
# logger used. Usage: scripts/mcap-logger-load.sh [publishers] [rate per publisher] [seconds]
# [subscribers besides the logger]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/target/release"
pubs="${1:-4}"; rate="${2:-5000}"; secs="${3:-10}"; subs="${4:-1}"
dir="$(mktemp -d)"
port=$(( 20000 + RANDOM % 20000 ))
cat > "$dir/load.moos" <<MOOS
ServerPort = $port
Community  = load
ProcessConfig = pLogMCAP
{
  AppTick = 50
  log_dir = $dir
  appcast_request = false
}
MOOS
cpu() { awk '{print ($14 + $15) / 100}' "/proc/$1/stat"; }
split() { awk '{print "user " $14/100 " sys " $15/100}' "/proc/$1/stat"; }
"$bin/moosdb-lite" "$dir/load.moos" > "$dir/db.log" 2>&1 &
db=$!
sleep 0.5
"$bin/pLogMCAP" "$dir/load.moos" > "$dir/logger.log" 2>&1 &
logger=$!
sleep 1
"$bin/moos-bench" --moos_port "$port" -n "$pubs" -m "$subs" --rate "$rate" --duration "$secs" --size 64
db_cpu=$(cpu $db); log_cpu=$(cpu $logger); echo "db $(split $db), logger $(split $logger)" >&2
for p in $db $logger; do for t in /proc/$p/task/*; do echo "$(cat $t/comm): $(grep -h ctxt $t/status | tr "\n" " ")"; done; done >&2
kill -TERM $logger; wait $logger || true
kill -TERM $db; wait $db || true
f=$(ls "$dir"/*.mcap)
bench=$("$bin/moos-mcap" info --json "$f" | python3 -c 'import json,sys; d=json.load(sys.stdin); print(sum(v["count"] for k,v in d["topics"].items() if k.startswith("/BENCH_")), d["bytes"], d["moos_messages"])')
echo "{\"logged_bench_messages\": ${bench%% *}, \"file_bytes_and_moos_messages\": \"${bench#* }\", \"db_cpu_s\": $db_cpu, \"logger_cpu_s\": $log_cpu}"
grep -h "dropped" "$dir/logger.log" | tail -1
rm -rf "$dir"
