#!/usr/bin/env bash
# Every test of the project: the Rust suite, then the Python package's (which builds the
# extension into its own virtualenv; see python/run-tests.sh). Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test
bash python/run-tests.sh
