#!/usr/bin/env bash
# The paper's four-vehicle study as a fleet: four vehicle communities (alpha, bravo, charlie,
# delta: moosdb-lite, uSimAUV, pGuideDCF, pShareLite each) and a shoreside (moosdb-lite,
# pShareLite, pLogMCAP), all from mission/fleet/*.moos through one moos-launch, until
# DCF_COMPLETE=true on every bus; then `dcf-sim run` of the same scenario
# (mission/fleet/figure_3_fleet.json: the robust profile, agent_radius 2 m, as the fleet) and
# one report of the fleet beside it: each vehicle, the closest pair, one map with every path
# (out/fleet/fleet_summary.json, fleet.svg, fleet.png).
# Exit code 0 only when every vehicle reached its way-points without a collision.
# BIN_DIR=target/debug uses executables already built there instead of a release build.
# Extra arguments go to moos-launch (e.g. --timeout 600).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
out=out/fleet                       # the missions' trajectory_file and log_dir
if [ -n "${BIN_DIR:-}" ]; then
  bin="$(cd "$BIN_DIR" && pwd)"
else
  echo "== building (release) ==" >&2
  cargo build --release --workspace --bins --quiet
  bin="$root/target/release"
fi
rm -f "$out"/*_trajectory.csv
echo "== running the fleet: mission/fleet/*.moos ==" >&2
set +e
"$bin/moos-launch" mission/fleet/*.moos --bin-dir "$bin" --until DCF_COMPLETE=true --timeout 900 "$@"
launch=$?
set -e
echo "== the same scenario in dcf-sim ==" >&2
"$bin/dcf-sim" run mission/fleet/figure_3_fleet.json \
  --summary "$out/dcf-sim_summary.json" --trajectory "$out/dcf-sim_trajectory.csv" > /dev/null
echo "== the fleet ==" >&2
report=0
"$bin/mission-report" mission/fleet/{alpha,bravo,charlie,delta}.moos \
  --sim-trajectory "$out/dcf-sim_trajectory.csv" --out "$out" || report=1
log="$(ls -t "$out"/shoreside_*.mcap 2>/dev/null | head -n 1 || true)"
if [ -n "$log" ]; then
  echo "log       $log ($("$bin/moos-mcap" info --short "$log"))"
fi
exit $(( launch != 0 ? launch : report ))
