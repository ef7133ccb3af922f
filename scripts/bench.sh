#!/usr/bin/env bash
# The main job: builds everything, runs the bench mission (moosdb-lite, uSimAUV, pGuideDCF)
# until the vehicle reaches its last way-point, then prints the summary and writes the plot.
# Needs only the Rust toolchain. Extra arguments go to moos-launch (e.g. --timeout 600).
#
#   bash scripts/bench.sh                 # the bench mission at MOOSTimeWarp 10
#   BENCH_MISSION=mission/dive.moos BENCH_OUT=out/dive bash scripts/bench.sh
#   bash scripts/bench.sh --live          # to watch: MOOSTimeWarp 1, pFoxglove and its map page;
#                                         # the vehicle waits for DEPLOY from the page
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
live=false
if [ "${1:-}" = "--live" ]; then
  live=true
  shift
fi
mission="${BENCH_MISSION:-mission/bench.moos}"
# where the mission writes its trajectory and its log (pLogMCAP's log_dir)
out="${BENCH_OUT:-out/bench}"
echo "== building (release) ==" >&2
cargo build --release --workspace --bins --quiet
bin="$root/target/release"
rm -f "$out/trajectory.csv"
started="$(mktemp)"
timeout=600
if $live; then
  # The same mission, beside the original (its relative paths hold), at MOOSTimeWarp 1, with
  # pFoxglove and a guidance that waits for DEPLOY.
  ws="${LIVE_WS_PORT:-8765}"
  map="${LIVE_MAP_PORT:-8766}"
  live_mission="$(dirname "$mission")/.live_$(basename "$mission")"
  trap 'rm -f "$live_mission"' EXIT
  awk -v ws="$ws" -v map="$map" '
    /^[[:space:]]*MOOSTimeWarp[[:space:]]*=/ { print "MOOSTimeWarp = 1"; next }
    /^[[:space:]]*active_at_start[[:space:]]*=/ { print "  active_at_start = false   // DEPLOY from the map page starts it"; next }
    /^[[:space:]]*Run[[:space:]]*=[[:space:]]*pGuideDCF/ { print; print "  Run = pFoxglove @ NewConsole = false"; next }
    { print }
    END {
      print ""
      print "ProcessConfig = pFoxglove"
      print "{"
      print "  AppTick  = 20"
      print "  bind     = 127.0.0.1:" ws
      print "  map_bind = 127.0.0.1:" map
      print "  allow_publish = DEPLOY, MOOS_MANUAL_OVERRIDE, DCF_WAYPOINTS, DCF_ACTIVE"
      print "}"
    }' "$mission" > "$live_mission"
  mission="$live_mission"
  timeout=7200
  echo "== live: open http://127.0.0.1:$map/ (the map page) and press DEPLOY; Foxglove: ws://127.0.0.1:$ws ==" >&2
fi
echo "== running $mission (progress: way-point index as it changes) ==" >&2
set +e
"$bin/moos-launch" "$mission" --bin-dir "$bin" --until DCF_COMPLETE=true --timeout "$timeout" --watch DCF_WPT_INDEX "$@"
launch=$?
set -e
echo "== summary ==" >&2
# pLogMCAP's file of this run: a survey's phases and fixes come from it.
log="$(find "$out" -maxdepth 1 -name '*.mcap' -newer "$started" -printf '%T@ %p\n' 2>/dev/null | sort -rn | head -n 1 | cut -d' ' -f2- || true)"
rm -f "$started"
set +e
"$bin/mission-report" "$mission" ${log:+--log "$log"}
report=$?
set -e
if [ -n "$log" ]; then
  echo "log       $log ($("$bin/moos-mcap" info --short "$log"); open it in Foxglove, or moos-mcap info|cat|replay it)"
fi
exit $(( launch != 0 ? launch : report ))
