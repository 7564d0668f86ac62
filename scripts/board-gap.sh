#!/usr/bin/env bash
# Where the embedded profile's size gap to the default comes from: every
# G-code file of the corpus encoded four ways, one line per file:
#   FILE SIZE DEFAULT MODEL2_8K EMBEDDED XZ
# DEFAULT = model 2 in 2 MiB blocks (`gcz encode`), MODEL2_8K = model 2 in
# the embedded profile's 8 KiB blocks (`--block-size 8K`), EMBEDDED =
# model 3 in 8 KiB blocks (`--profile embedded`), XZ = `xz -9e -T1`.
#   scripts/board-gap.sh [GCZ] [CORPUS]   (default: gcz on PATH, ../shared/corpus)
set -euo pipefail
gcz=$(command -v "${1:-gcz}")
corpus="${2:-$(dirname "$0")/../../shared/corpus}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$corpus"
awk -F'\t' 'NR > 1 && $5 != "stl" && $5 != "bgcode" {print $1}' MANIFEST.tsv | while read -r f; do
  "$gcz" encode -q -f -T1 "$f" -o "$tmp/a" >/dev/null
  "$gcz" encode -q -f -T1 --block-size 8K "$f" -o "$tmp/b" >/dev/null
  "$gcz" encode -q -f -T1 --profile embedded "$f" -o "$tmp/d" >/dev/null
  echo "$f $(stat -c %s "$f") $(stat -c %s "$tmp/a") $(stat -c %s "$tmp/b") $(stat -c %s "$tmp/d") $(xz -9e -T1 -c "$f" | wc -c)"
done
