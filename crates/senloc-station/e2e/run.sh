#!/usr/bin/env bash
# The station's map end to end: installs Debian's chromium (when missing) and npm's
# playwright-core (into this folder), starts `senloc station` on a free loopback port with
# a new database, and drives the map in headless Chromium (map.mjs): reports posted, the
# sensor appears, moves and its ellipse shrinks; a screenshot is saved in e2e/out/.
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
if [ ! -d "$here/node_modules/playwright-core" ]; then
  (cd "$here" && npm install --no-audit --no-fund --silent)
fi
cargo build -q -p senloc --manifest-path "$root/Cargo.toml"
bin="$root/target/debug/senloc"
work="$(mktemp -d)"
port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
RUST_LOG=warn "$bin" station --db "$work/e2e.sqlite" --listen "127.0.0.1:$port" >"$work/out.log" 2>"$work/err.log" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
for _ in $(seq 1 100); do
  if grep -q listening "$work/out.log" 2>/dev/null; then break; fi
  sleep 0.1
done
mkdir -p "$here/out"
STATION="http://127.0.0.1:$port" OUT="$here/out" timeout 120 node "$here/map.mjs"
echo "screenshot: $here/out/map.png"
echo "e2e: 1 passed, 0 failed"
