#!/usr/bin/env bash
# The Python package's tests on a fresh machine: a virtualenv, the test requirements,
# the extension built and installed, pytest. Exits non-zero on any failure.
#
#   bash python/run-tests.sh [PYTEST ARGS...]
#
# Knobs (environment):
#   QGAIL_PY_VENV       the virtualenv (default: python/.venv, git-ignored; reused if present)
#   QGAIL_PY_PROFILE    cargo profile of the extension (default: pytest, see below)
#   CARGO_TARGET_DIR    build directory (default: python/target)
#
# Build cost: the extension links all of qgail's dependencies (candle, nalgebra, …), and
# compiling them from cold is most of this script's time. The default profile `pytest`
# (python/Cargo.toml) compiles without optimisation or debug info, the cheapest build;
# the tests are small enough for the unoptimised simulator. QGAIL_PY_PROFILE=release
# tests the build `pip install ./python` makes. (Sharing the root's target/ does not pay:
# the dev-dependencies of the root's `cargo test` and PyO3 turn on different features of
# shared crates, so cargo recompiles nearly all of them anyway.)
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
VENV="${QGAIL_PY_VENV:-$HERE/.venv}"
PROFILE="${QGAIL_PY_PROFILE:-pytest}"
PYTHON="${PYTHON:-python3}"

start=$(date +%s)
if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.9,<2" numpy "gymnasium>=1.0,<2" pennylane pytest tensorboard \
    "minari[create,hdf5]" pillow jax pytest-mock flaky
echo "run-tests.sh: virtualenv ready after $(( $(date +%s) - start )) s"

# `maturin develop` builds the extension and installs it into the virtualenv.
(cd "$HERE" && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" \
    "$VENV/bin/maturin" develop --quiet --profile "$PROFILE" --locked)
echo "run-tests.sh: extension built ($PROFILE) after $(( $(date +%s) - start )) s"

cd "$HERE"
status=0
"$VENV/bin/python" -m pytest -q tests "$@" || status=$?
# PennyLane's own device test suite, analytic and with shots (it runs the `pytest` on PATH;
# the skipped tests and why are in docs/python.md).
for shots in "" "--shots 10000"; do
    # shellcheck disable=SC2086
    PATH="$VENV/bin:$PATH" "$VENV/bin/pl-device-test" --device qgail.qubit $shots -q \
        -p no:cacheprovider || status=$?
done
echo "run-tests.sh: done after $(( $(date +%s) - start )) s (pytest exit $status)"
exit "$status"
