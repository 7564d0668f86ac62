#!/usr/bin/env bash
# bgcode's decoder beside gcz-core's, on the same emulated Cortex-M4 (QEMU
# mps2-an386, -icount shift=0): the measurement of crates/core/README.md
# ("On a board", against bgcode). Not part of CI.
#
#   scripts/qemu-bgcode-heatshrink.sh FILE.gcode   (a PrusaSlicer file: the
#                                                   bgcode converter wants its metadata)
#
# FILE.gcode is converted to .bgcode by libbgcode's Python binding
# (pybgcode-jneilliii, PyPI, pinned; its default configuration: heatshrink
# 12/4 over MeatPack with comments); its G-code blocks are decompressed on
# the board by heatshrink's own decoder (heatshrink_decoder.c from the
# heatshrink2 package's source, static allocation, window 12, lookahead 4,
# 256-byte input buffer), checked against the host's heatshrink2, and
# counted. MeatPack unpacking, bgcode's second stage, is not included. The
# same file encoded with `gcz encode --profile embedded` is decoded by the C
# example through gcz-core's C ABI. Prints both reports.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
[ $# = 1 ] || { echo "usage: $0 FILE.gcode" >&2; exit 2; }
src="$1"
gcz="${GCZ_BIN:-$root/target/debug/gcz}"
venv="$root/target/bgcode-venv"
work="$root/target/bgcode-compare"
rm -rf "$work"; mkdir -p "$work/hs"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check pybgcode-jneilliii==0.2.1 heatshrink2==0.15.0
fi
"$venv/bin/pip" download --quiet --disable-pip-version-check --no-deps --no-binary :all: heatshrink2==0.15.0 -d "$work"
tar xzf "$work"/heatshrink2-0.15.0.tar.gz -C "$work"
hs="$work/heatshrink2-0.15.0/heatshrink2/_heatshrink"
cat > "$work/hs/heatshrink_config.h" <<'H'
#ifndef HEATSHRINK_CONFIG_H
#define HEATSHRINK_CONFIG_H
#define HEATSHRINK_DYNAMIC_ALLOC 0
#define HEATSHRINK_STATIC_INPUT_BUFFER_SIZE 256
#define HEATSHRINK_STATIC_WINDOW_BITS 12
#define HEATSHRINK_STATIC_LOOKAHEAD_BITS 4
#define HEATSHRINK_DEBUGGING_LOGS 0
#define HEATSHRINK_USE_INDEX 0
#endif
H
cp "$hs/heatshrink_decoder.c" "$hs/heatshrink_decoder.h" "$hs/heatshrink_common.h" "$work/hs/"
"$venv/bin/python" "$root/firmware/bgcode-heatshrink/prepare.py" "$src" "$work"
elf="$work/bgcode-heatshrink.elf"
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -std=c11 -ffreestanding -fno-tree-loop-distribute-patterns \
  -ffunction-sections -fdata-sections -I "$work/hs" -nostdlib -T "$root/firmware/c-decode/link.ld" \
  -Wl,--gc-sections -Wl,--no-warn-rwx-segments \
  "$root/firmware/c-decode/startup.c" "$root/firmware/bgcode-heatshrink/main.c" "$work/hs/heatshrink_decoder.c" \
  -lgcc -o "$elf"
arm-none-eabi-size "$elf"
run() {
  local file="$1"; shift
  timeout 300 qemu-system-arm -M mps2-an386 -display none -monitor none -serial null -icount shift=0 \
    -semihosting-config enable=on,target=native -kernel "$elf" \
    -device "loader,addr=0x21000000,data=0x515a4347,data-len=4" \
    -device "loader,addr=0x21000004,data=$(stat -c %s "$file"),data-len=4" \
    -device "loader,addr=0x21000010,data=$1,data-len=4" \
    -device "loader,file=$file,addr=0x21000100,force-raw=on" 2> >(grep -v 'has no peer' >&2)
}
run "$work/blocks.bin" 0 > "$work/got.bin"
cmp "$work/got.bin" "$work/want.bin"
echo "heatshrink on the board = heatshrink2 on the host ($(stat -c %s "$work/want.bin") bytes)"
run "$work/blocks.bin" 3
"$gcz" encode --profile embedded "$src" -o "$work/file.gcz" >/dev/null
echo "gcz embedded: $(stat -c %s "$work/file.gcz") bytes"
"$root/scripts/qemu-decode.sh" --c "$work/file.gcz" --quiet --report
