#!/usr/bin/env bash
# The Python package's CI: a fresh virtual environment with the pinned test requirements,
# the package built from this checkout (`pip install ./python`: maturin, a release build of
# crates/senloc-py), the `senloc` CLI for the parity tests, then pytest (the docs'
# examples included). Needs Rust and CPython 3.9+ with pip; reaches only PyPI (pip).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
python=${PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$python" -m venv "$work/venv"
venv="$work/venv/bin"
# The build backend runs the venv's `maturin` command.
export PATH="$venv:$PATH"
"$venv/python" -m pip install -q --upgrade pip
"$venv/python" -m pip install -q -r python/requirements-test.txt
# maturin is among the requirements: no second download into an isolated build env.
"$venv/python" -m pip install -q --no-build-isolation ./python
# The CLI the parity tests run: given, or the one `cargo test` built (.ci/run runs it
# first), or a release build.
if [[ -z "${SENLOC_BIN:-}" ]]; then
  if [[ -x target/debug/senloc && "${CI:-}" == "true" ]]; then
    SENLOC_BIN=$PWD/target/debug/senloc
  else
    cargo build --release --locked -p senloc
    SENLOC_BIN=$PWD/target/release/senloc
  fi
fi
export SENLOC_BIN
# Run from outside the checkout's python/ folder so that `import senloc` is the installed
# package, not the source folder (which has no compiled module).
(cd "$work" && "$venv/python" -m pytest -q -p no:cacheprovider "$OLDPWD/python/tests")
echo "python/ci.sh took $((SECONDS - start)) s" >&2
