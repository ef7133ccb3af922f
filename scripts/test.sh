#!/usr/bin/env bash
# The whole test suite, from a fresh clone: sets up the pinned Python peers and the pinned npm
# peers (MCAP readers, the Foxglove WebSocket client, playwright-core) and Debian's Chromium,
# then runs every test of the workspace. A test whose peer is missing fails; none
# is skipped.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash scripts/setup-python.sh
bash scripts/setup-node.sh
bash scripts/setup-browser.sh
export MOOS_LITE_PYTHON="$root/.venv/bin/python"
# cargo test --workspace builds every executable the end-to-end tests run (see tests/src/lib.rs).
export E2E_PREBUILT=1
cargo test --workspace --locked --no-fail-fast "$@"
