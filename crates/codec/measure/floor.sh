#!/bin/bash
# floor.sh DIR : decode floors of model 2 for every DIR/*.gcz (see README.md
# beside this script). $GCZ: a gcz binary built with floor.patch applied.
set -euo pipefail
GCZ=${GCZ:-target/release/gcz}
for f in "$1"/*.gcz; do
  GCZ_FLOOR=1 "$GCZ" decode -T 1 -f "$f" -o /dev/null 2>&1 |
    awk -v f="$(basename "$f")" '/^FLOOR/{n+=$2; a+=$3; b+=$4}
      END{if (a>0) printf "%s %d %.1f %.1f\n", f, n, n/a*1e3, n/b*1e3}'
done | python3 -c '
import sys, statistics
r = [l.split() for l in sys.stdin]
for x in r: print(*x)
print("files", len(r), "per-file median MB/s: replay+write", statistics.median(float(x[2]) for x in r),
      "| + predictors", statistics.median(float(x[3]) for x in r))'
