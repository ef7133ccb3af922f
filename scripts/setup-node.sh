#!/usr/bin/env bash
# Installs the Foxglove app's MCAP reader, the second independent reader the tests check our
# files with: npm @mcap/core and @foxglove/wasm-zstd, and Foxglove's own JSON schemas
# (@foxglove/schemas, checked with ajv), at the versions pinned in
# crates/moos-mcap/tests/js/package-lock.json, into that folder's node_modules.
# Needs Node.js (18 or later) and npm. Idempotent: an install that matches the lock file is
# left as it is.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
js="$root/crates/moos-mcap/tests/js"
node="${MOOS_LITE_NODE:-node}"
if ! command -v "$node" >/dev/null || ! command -v npm >/dev/null; then
  echo "Node.js and npm are needed for the @mcap/core reader the tests use (Debian: apt install nodejs npm)" >&2
  exit 1
fi
major=$("$node" -p 'process.versions.node.split(".")[0]')
if [ "$major" -lt 18 ]; then
  echo "Node.js $("$node" --version) is too old for @mcap/core: 18 or later is needed" >&2
  exit 1
fi
# npm writes node_modules/.package-lock.json on install: the same as the lock means installed.
if [ -f "$js/node_modules/.package-lock.json" ] && "$node" - "$js" <<'JS' 2>/dev/null
const fs = require("fs");
const dir = process.argv[2];
const lock = JSON.parse(fs.readFileSync(`${dir}/package-lock.json`)).packages;
const have = JSON.parse(fs.readFileSync(`${dir}/node_modules/.package-lock.json`)).packages;
for (const [k, v] of Object.entries(lock)) {
  if (k && (!have[k] || have[k].version !== v.version)) process.exit(1);
}
JS
then
  exit 0
fi
echo "installing the @mcap/core reader into $js/node_modules" >&2
npm ci --prefix "$js" --no-audit --no-fund --loglevel=error
"$node" --input-type=module -e "import('$js/node_modules/@mcap/core/dist/esm/index.js').then(() => console.error('node peer ready: @mcap/core'))"
