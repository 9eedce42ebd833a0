#!/usr/bin/env bash
# The station's map end to end: installs Debian's chromium (when missing) and npm's
# playwright-core and axe-core (into this folder, at the versions package-lock.json pins),
# builds `senloc`, makes a small MBTiles file (mbtiles.py), and drives the map in headless
# Chromium (map.mjs, which starts its own stations on free loopback ports with new
# databases); screenshots are saved in e2e/out/.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
if ! command -v chromium >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
if ! command -v node >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm >/dev/null
fi
if [ ! -d "$here/node_modules/playwright-core" ] || [ ! -d "$here/node_modules/axe-core" ]; then
  (cd "$here" && npm ci --no-audit --no-fund --silent)
fi
cargo build -q -p senloc --manifest-path "$root/Cargo.toml"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 "$here/mbtiles.py" "$work/field.mbtiles"
mkdir -p "$here/out"
SENLOC="$root/target/debug/senloc" WORK="$work" MBTILES="$work/field.mbtiles" OUT="$here/out" \
  timeout 300 node "$here/map.mjs"
