#!/bin/bash
# Where an update's time goes, phase by phase (TSC cycles per spliced
# update, the fastest of N runs of the bench's layer loop for each phase).
#
#   crates/traverse/measure/phases.sh ["bunny grid:10x8"] [runs]
#
# Copies the tracked files of this checkout next to it (../gcz-phases, so
# that the case example finds ../shared/corpus as from the checkout),
# applies phases.py to the copy, builds the case example there
# (CARGO_TARGET_DIR ../gcz-phases-target) and runs it. The checkout itself
# is not changed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
copy=$(dirname "$root")/gcz-phases
rm -rf "$copy"; mkdir -p "$copy"
(cd "$root" && git ls-files -z | xargs -0 -I{} cp --parents {} "$copy/")
python3 "$here/phases.py" "$copy"
cd "$copy"
CARGO_TARGET_DIR="$(dirname "$root")/gcz-phases-target" cargo build --release -p gcz-planner --example case 2>&1 | grep -E "^error" -A5 || true
"$(dirname "$root")/gcz-phases-target/release/examples/case" "${1:-bunny grid:10x8}" --runs "${2:-20}"
