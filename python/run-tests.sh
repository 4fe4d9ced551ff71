#!/usr/bin/env bash
# The Python package's tests on a fresh machine: a virtualenv, the test requirements,
# the extension built and installed, pytest. Exits non-zero on any failure.
#
#   bash python/run-tests.sh [PYTEST ARGS...]
#
# Knobs (environment):
#   QGAIL_PY_VENV       the virtualenv (default: python/.venv, git-ignored; reused if present)
#   QGAIL_PY_PROFILE    cargo profile of the extension (default: dev, see below)
#   CARGO_TARGET_DIR    build directory (default: the root crate's target/, see below)
#
# Build cost: a cold optimised build of the extension compiles all of qgail's dependencies
# (candle, nalgebra, …), which is most of this script's time. By default it therefore
# builds in the root crate's target/ with the `dev` profile of python/Cargo.toml, whose
# settings equal the root's dev/test profiles (dependencies at opt-level 3), and with
# python/Cargo.lock pinning the root's versions: after `cargo test` at the root (as .ci/run
# does first) the dependencies are reused and only qgail itself, PyO3 and the extension
# compile. Set QGAIL_PY_PROFILE=release for the build `pip install ./python` makes.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(dirname "$HERE")"
VENV="${QGAIL_PY_VENV:-$HERE/.venv}"
PROFILE="${QGAIL_PY_PROFILE:-dev}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
PYTHON="${PYTHON:-python3}"

start=$(date +%s)
if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.9,<2" numpy "gymnasium>=1.0,<2" pennylane pytest
echo "run-tests.sh: virtualenv ready after $(( $(date +%s) - start )) s"

# `maturin develop` builds the extension and installs it into the virtualenv.
(cd "$HERE" && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" \
    "$VENV/bin/maturin" develop --quiet --profile "$PROFILE" --locked)
echo "run-tests.sh: extension built ($PROFILE) after $(( $(date +%s) - start )) s"

cd "$HERE"
status=0
"$VENV/bin/python" -m pytest -q tests "$@" || status=$?
echo "run-tests.sh: done after $(( $(date +%s) - start )) s (pytest exit $status)"
exit "$status"
