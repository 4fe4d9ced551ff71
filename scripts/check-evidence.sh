#!/usr/bin/env bash
# The committed study's evidence (docs/results/evidence.zip, written by `qgail reproduce ...
# --evidence`) redraws the committed figures and results.md byte for byte: it is drawn again
# into a temporary folder, from the archive alone (an empty experts cache, no runs), with the
# flags of the `Command:` line of docs/results/results.md, and every file is compared with
# the committed one. Without an evidence file it says so and passes. Exits non-zero naming
# each file that differs.
set -euo pipefail
cd "$(dirname "$0")/.."
results=docs/results
evidence=$results/evidence.zip
if [[ ! -f $evidence ]]; then
  echo "check-evidence: no $evidence (the sealed study has not been exported yet); nothing to check"
  exit 0
fi
# `Command: \`qgail reproduce all --seeds ...\``: the target, then the flags.
command=$(sed -n 's/^Command: `qgail reproduce \([^`]*\)`.*/\1/p' "$results/results.md" | head -n 1)
if [[ -z $command ]]; then
  echo "check-evidence: $results/results.md has no \`Command: \`qgail reproduce ...\`\` line" >&2
  exit 1
fi
read -r target flags <<<"$command"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/experts"
cargo build --quiet --bin qgail
qgail=${CARGO_TARGET_DIR:-target}/debug/qgail
draw() {
  # shellcheck disable=SC2086 # $flags is the flag list of the Command: line
  QGAIL_EXPERTS="$tmp/experts" "$qgail" reproduce "$1" $flags \
    --from-evidence "$evidence" --out "$tmp/$1" >"$tmp/$1.log" 2>&1 || {
    cat "$tmp/$1.log" >&2
    echo "check-evidence: drawing $1 from $evidence failed" >&2
    exit 1
  }
}
draw "$target"
draw appendix
differ=0
compare() { # committed drawn
  if [[ ! -f $2 ]]; then
    echo "check-evidence: $1: not drawn from the evidence" >&2
    differ=1
  elif ! cmp -s "$1" "$2"; then
    echo "check-evidence: $1 differs from its redraw from the evidence" >&2
    differ=1
  fi
}
compare "$results/results.md" "$tmp/$target/results.md"
for f in "$tmp/$target"/figures/*.png; do
  compare "$results/$(basename "$f")" "$f"
done
for f in "$tmp"/appendix/figures/*.png; do
  compare "$results/$(basename "$f")" "$f"
done
if ((differ)); then
  exit 1
fi
echo "check-evidence: $evidence redraws $results/results.md and every figure byte for byte"
