#!/usr/bin/env bash
# Compares two gcz binaries on every G-code file of a corpus, in one run:
# each file is encoded (-T 1) and decoded by OLD, then by NEW, and checked
# byte for byte; prints per file
#   OLD_SIZE OLD_ENC_CPU OLD_DEC_CPU NEW_SIZE NEW_ENC_CPU NEW_DEC_CPU ORIGINAL FILE
# (CPU = user + sys seconds from /usr/bin/time), then the totals.
#   scripts/compare-gcz.sh OLD NEW [CORPUS]   (CORPUS: ../shared/corpus)
set -euo pipefail
old=$1
new=$2
corpus=${3:-../shared/corpus}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cpu() {
  /usr/bin/time -f "%U %S" -o "$tmp/t" "$@" >/dev/null 2>&1
  awk '{print $1 + $2}' "$tmp/t"
}
find "$corpus" -type f \( -name '*.gcode' -o -name '*.gco' -o -name '*.nc' -o -name '*.g' -o -name '*.ngc' \) | sort |
  while read -r f; do
    row=""
    for g in "$old" "$new"; do
      e=$(cpu "$g" encode -T 1 -f "$f" -o "$tmp/x.gcz")
      d=$(cpu "$g" decode -T 1 -f "$tmp/x.gcz" -o "$tmp/x.out")
      cmp -s "$tmp/x.out" "$f" || { echo "MISMATCH $g $f" >&2; exit 1; }
      row="$row$(stat -c %s "$tmp/x.gcz") $e $d "
    done
    echo "$row$(stat -c %s "$f") $f"
  done | tee "$tmp/rows"
awk '{s1 += $1; e1 += $2; d1 += $3; s2 += $4; e2 += $5; d2 += $6; n++}
  END {printf "%d files: size %d -> %d, encode CPU %.2f -> %.2f s (x%.3f), decode CPU %.2f -> %.2f s (x%.3f)\n",
       n, s1, s2, e1, e2, e2 / e1, d1, d2, d2 / d1}' "$tmp/rows"
