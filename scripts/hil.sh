#!/usr/bin/env bash
# The hardware-in-the-loop bench: the vehicle's configuration (config/iver2/) with iIver2 on a real
# serial line (a pseudo-terminal) to the simulated Iver 2 front seat (iver2-frontseat), uSimAUV as
# the sonar alone, until DCF_COMPLETE=true; then the same summary and plot as the main job.
#   bash scripts/hil.sh             # mission/hil.moos: a route at 3 m through the bench's rocks
#   bash scripts/hil.sh --survey    # mission/hil_survey.moos: the survey (docs/survey.md)
# Needs only the Rust toolchain. Extra arguments go to moos-launch.
set -euo pipefail
cd "$(dirname "$0")/.."
mission=mission/hil.moos
out=out/hil
if [ "${1:-}" = "--survey" ]; then
  shift
  mission=mission/hil_survey.moos
  out=out/hil_survey
fi
BENCH_MISSION="$mission" BENCH_OUT="$out" exec bash scripts/bench.sh --watch IVER_STATE "$@"
