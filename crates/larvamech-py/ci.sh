#!/usr/bin/env bash
# CI for the Python package: a virtual environment under target/ (kept between runs), the
# package installed into it the way the README says (`pip install ./crates/larvamech-py`, a
# release build), then its pytest suite against the command line built by `cargo test`.
#
#   crates/larvamech-py/ci.sh [--setup-only | --build-only]
#
# --setup-only: the environment and its packages, no build, no tests. --build-only: those and
# the package's build and install, no tests. .ci/run starts both in the background, beside the
# workspace's build (which leaves a core idle while it compiles the engine), and runs this script
# again in full once the workspace's tests have passed: the install then finds the extension
# built and only repackages it.
set -euo pipefail
cd "$(dirname "$0")/../.."

venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
  maturin numpy pandas xarray "dask[distributed]" gymnasium tqdm pytest matplotlib
if [ "${1:-}" = --setup-only ]; then
  exit 0
fi
# The extension's build tree stays under target/ too, so a second run rebuilds only what changed.
export CARGO_TARGET_DIR="$PWD/target/py"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
  ./crates/larvamech-py
if [ "${1:-}" = --build-only ]; then
  exit 0
fi
# The tests compare with the command line: the binary `cargo test --workspace` built.
if [ ! -x target/debug/larvamech ]; then
  cargo build --locked -p larvamech-cli
fi
export LARVAMECH_CLI="$PWD/target/debug/larvamech"
cd crates/larvamech-py
# The package's Python sources live in python/, so the installed package is the one imported;
# the tests import their helpers from tests/conftest.py (pytest's default import mode).
"../../$venv/bin/python" -m pytest -q -p no:cacheprovider tests
