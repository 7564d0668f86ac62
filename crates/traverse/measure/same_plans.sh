#!/bin/bash
# Checks that a gcz build plans exactly as a reference build: `gcz plan`
# with both on the cases below, and paths.txt, corners.txt and plan.gcode
# compared byte for byte (metrics.json holds timings, so it differs).
#
#   crates/traverse/measure/same_plans.sh NEW_GCZ REF_GCZ [BUNNY_STL]
#
# e.g. crates/traverse/measure/same_plans.sh target/release/gcz /work/ref/gcz-ref \
#        ../shared/corpus/stl/stanford_bunny_JerryAZR.stl
# Cases (the thesis's, see crates/planner/README.md): the bunny's grid:10x8,
# grid:23x18 and random:100 (only with BUNNY_STL), the sphere's grid:21x21 and
# random:400, the cube's random:400 and the holed block's grid:26x16, with
# `proposed`; and modified-hierholzer on the sphere's grid:21x21. Exits 1 on
# any difference.
set -uo pipefail
NEW=$1
REF=$2
BUNNY=${3:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cases=(
  "--solid sphere --cells grid:21x21 --algorithm proposed"
  "--solid sphere --cells random:400 --algorithm proposed"
  "--solid cube --cells random:400 --algorithm proposed"
  "--solid holed-block --cells grid:26x16 --algorithm proposed"
  "--solid sphere --cells grid:21x21 --algorithm modified-hierholzer"
)
if [ -n "$BUNNY" ]; then
  cases+=(
    "--stl $BUNNY --cells grid:10x8 --algorithm proposed"
    "--stl $BUNNY --cells grid:23x18 --algorithm proposed"
    "--stl $BUNNY --cells random:100 --algorithm proposed"
  )
else
  echo "no BUNNY_STL given: the bunny cases are not checked"
fi
fail=0
for c in "${cases[@]}"; do
  # shellcheck disable=SC2086
  "$NEW" plan $c -o "$tmp/new" -f >/dev/null || { echo "FAIL (new build) $c"; fail=1; continue; }
  # shellcheck disable=SC2086
  "$REF" plan $c -o "$tmp/ref" -f >/dev/null || { echo "FAIL (reference) $c"; fail=1; continue; }
  same=1
  for f in paths.txt corners.txt plan.gcode; do
    if ! cmp -s "$tmp/new/$f" "$tmp/ref/$f"; then
      echo "DIFF $f: $c"
      same=0
      fail=1
    fi
  done
  [ $same = 1 ] && echo "same: $c ($(wc -c <"$tmp/new/plan.gcode") bytes of G-code)"
done
exit $fail
