#!/usr/bin/env bash
# The main job: builds everything, runs the bench mission (moosdb-lite, uSimAUV, pGuideDCF)
# until the vehicle reaches its last way-point, then prints the summary and writes the plot.
# Needs only the Rust toolchain. Extra arguments go to moos-launch (e.g. --timeout 600).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
mission="${BENCH_MISSION:-mission/bench.moos}"
# where the mission writes its trajectory and its log (pLogMCAP's log_dir)
out="${BENCH_OUT:-out/bench}"
echo "== building (release) ==" >&2
cargo build --release --workspace --bins --quiet
bin="$root/target/release"
rm -f "$out/trajectory.csv"
echo "== running $mission (progress: way-point index as it changes) ==" >&2
set +e
"$bin/moos-launch" "$mission" --bin-dir "$bin" --until DCF_COMPLETE=true --timeout 600 --watch DCF_WPT_INDEX "$@"
launch=$?
set -e
echo "== summary ==" >&2
set +e
"$bin/mission-report" "$mission"
report=$?
set -e
# pLogMCAP's file of this run.
log="$(ls -t "$out"/*.mcap 2>/dev/null | head -n 1 || true)"
if [ -n "$log" ]; then
  echo "log       $log ($("$bin/moos-mcap" info --short "$log"); open it in Foxglove, or moos-mcap info|cat|replay it)"
fi
exit $(( launch != 0 ? launch : report ))
