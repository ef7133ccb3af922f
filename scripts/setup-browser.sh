#!/usr/bin/env bash
# Installs Debian's Chromium, the browser the map-page test (tests/tests/live.rs) opens
# headless through playwright-core (pinned in crates/moos-mcap/tests/js). Idempotent; needs
# root (or sudo) for apt on a machine without it. MOOS_LITE_CHROMIUM names another binary.
set -euo pipefail
exe="${MOOS_LITE_CHROMIUM:-/usr/bin/chromium}"
if [ -x "$exe" ]; then
  exit 0
fi
if [ -n "${MOOS_LITE_CHROMIUM:-}" ]; then
  echo "MOOS_LITE_CHROMIUM=$exe is not an executable" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "installing chromium needs root: apt-get install chromium" >&2; exit 1; }
  sudo=sudo
fi
echo "installing Debian's chromium for the map-page test" >&2
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends chromium >/dev/null
"$exe" --version >&2
