#!/bin/bash
# Deterministic costs of the bench's layer loops of modified Hierholzer and
# proposed (callgrind with its cache and branch simulation), and a rough
# cycle estimate: 0.33 per instruction, 10 per L1 miss, 80 per last-level
# miss, 15 per mispredicted branch (weights that put the two algorithms'
# estimates in about the ratio of their measured times on this machine).
#
#   cargo build --release -p gcz-planner --example case
#   crates/traverse/measure/cg.sh [target/release/examples/case] ["bunny grid:10x8"]
#
# The case example's --cg mode builds every layer's graph first and runs
# each algorithm's layer loop in a function of its own, so the inclusive
# costs of case::mh_layers and case::proposed_layers are the planning.
set -euo pipefail
BIN=${1:-target/release/examples/case}
CASE=${2:-bunny grid:10x8}
out=$(mktemp)
valgrind --tool=callgrind --branch-sim=yes --cache-sim=yes --callgrind-out-file="$out" "$BIN" "$CASE" --cg >/dev/null 2>&1
callgrind_annotate --inclusive=yes "$out" 2>/dev/null | grep -E "case::(mh|proposed)_layers \[" | python3 -c "
import sys,re
for l in sys.stdin:
    toks=re.sub(r'\([^)]*\)','',l).split()
    nums=[]
    for x in toks:
        if x == '.' or re.fullmatch(r'[0-9,]+', x):
            nums.append(int(x.replace(',','')) if x != '.' else 0)
        else:
            break
    name='MH' if 'mh_layers' in l else 'proposed'
    # Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw Bc Bcm Bi Bim
    ir,d1=nums[0],nums[4]+nums[5]; ll=nums[7]+nums[8]; bcm=nums[10]+nums[12]
    est=ir*0.33+d1*10+ll*80+bcm*15
    print(f'{name:9} Ir {ir/1e6:7.1f}M  D1miss {d1/1e3:6.0f}k  LLmiss {ll/1e3:5.0f}k  mispred {bcm/1e3:6.0f}k  est {est/1e6:6.1f}M cycles')
"
rm -f "$out"
