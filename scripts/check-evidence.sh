#!/usr/bin/env bash
# The committed study's evidence (docs/results/evidence.zip, written by `qgail reproduce ...
# --evidence`) redraws the committed figures and results.md byte for byte: it is drawn again
# into a temporary folder, from the archive alone (an empty experts cache, no runs), with the
# flags of the `Command:` line of docs/results/results.md, and every file is compared with
# the committed one (tests/evidence_check.rs, ignored by a plain `cargo test`). Without an
# evidence file it says so in one line and passes; otherwise it names each file that differs.
# CHECK_EVIDENCE_RESULTS names another folder laid out the same way (results.md, the figures
# and evidence.zip side by side), to try the check on a toy study.
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp)
trap 'rm -f "$log"' EXIT
# The test profile's build, which `cargo test` has just made: no second build of the tree.
if cargo test --quiet --test evidence_check -- --ignored --nocapture >"$log" 2>&1; then
  grep '^check-evidence:' "$log"
else
  cat "$log" >&2
  exit 1
fi
