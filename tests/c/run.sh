#!/bin/sh
# Builds libgcz.a, compiles tests/c/decode.c against it and checks that it
# decodes every testdata file exactly (the same as crates/capi/tests/c_program.rs,
# for use outside cargo test). Usage: tests/c/run.sh [target-dir]
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
target=${1:-${CARGO_TARGET_DIR:-$root/target}}
CC=${CC:-cc}
cd "$root"
CARGO_TARGET_DIR="$target" cargo build -q --release -p gcz-capi --lib
CARGO_TARGET_DIR="$target" cargo build -q --release --bin gcz
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
$CC -std=c99 -Wall -Wextra -Werror -O2 -I crates/capi/include tests/c/decode.c \
    "$target/release/libgcz.a" -lpthread -ldl -lm -o "$tmp/decode"
for f in testdata/*.gcode; do
    "$target/release/gcz" encode -q -f --block-size 8K "$f" -o "$tmp/x.gcz"
    "$tmp/decode" "$tmp/x.gcz" | cmp -s - "$f" || { echo "FAIL: $f"; exit 1; }
    "$tmp/decode" "$tmp/x.gcz" --no-seek | cmp -s - "$f" || { echo "FAIL (no seek): $f"; exit 1; }
    "$tmp/decode" "$tmp/x.gcz" --resume 500 2>/dev/null | cmp -s - "$f" || { echo "FAIL (resume): $f"; exit 1; }
    echo "ok $f"
done
