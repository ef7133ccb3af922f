#!/usr/bin/env bash
# The hardware-in-the-loop bench: the vehicle's configuration (config/iver2/) with iIver2 on a real
# serial line (a pseudo-terminal) to the simulated Iver 2 front seat (iver2-frontseat), uSimAUV as
# the sonar alone, until DCF_COMPLETE=true; then the same summary and plot as the main job.
# Needs only the Rust toolchain. Extra arguments go to moos-launch.
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH_MISSION=mission/hil.moos BENCH_OUT=out/hil exec bash scripts/bench.sh --watch IVER_STATE "$@"
