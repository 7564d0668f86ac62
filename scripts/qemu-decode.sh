#!/usr/bin/env bash
# Decodes a .gcz on an emulated Cortex-M4 (QEMU mps2-an386) with gcz-core,
# the way a printer's board would: firmware/qemu-decode, built for
# thumbv7em-none-eabihf, reads the file through gcz-core's ReadAt from a
# memory region standing for the SD card (loaded there by QEMU's
# -device loader) and writes the decoded G-code, line by line, to stdout
# through semihosting.
#
#   scripts/qemu-decode.sh FILE.gcz [--from-layer N] [--report] [--quiet]
#   scripts/qemu-decode.sh --calibrate N
#   scripts/qemu-decode.sh --c FILE.gcz [--from-layer N | --from-offset N |
#       --from-line N | --resume-after N | --resume-line-after N] [--getc]
#       [--report] [--quiet]
#
# --c runs the C firmware instead (firmware/c-decode/main.c, compiled with
# arm-none-eabi-gcc and linked against gcz-core's C ABI, the static library
# firmware/gcz-core-capi): --from-offset / --from-line seek to a decoded
# byte / line; --resume-after N prints N lines, saves gcz_core_tell's
# position, reopens and seeks there with gcz_core_seek_offset
# (--resume-line-after: gcz_core_seek_line) and prints the rest, so the
# output is the whole file again; --getc reads byte by byte.
#
# stdout: the decoded G-code (from the first line of layer N with
# --from-layer, as `gcz cat --from-layer N` prints it). Exit status 0 when
# the whole file was decoded and checked; non-zero on any decode error (the
# message on stderr), a panic or fault on the board, or the time limit
# (GCZ_QEMU_TIMEOUT seconds, 120 by default; 124 then).
# --report: the board's numbers on stderr (stack high-water mark, heap
# peak, card reads, instructions spent, under -icount shift=0).
# --quiet: decode and check without writing the G-code (for --report).
# --calibrate N: run a 2-instruction loop N times instead (checks the
# instruction count of --report).
# GCZ_QEMU_ELF: the firmware to run (default: build firmware/qemu-decode).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
usage() { echo "usage: $0 [--c] FILE.gcz [--from-layer N | --from-offset N | --from-line N | --resume-after N | --resume-line-after N] [--getc] [--report] [--quiet] | --calibrate N" >&2; exit 2; }

file="" mode=0 arg=0 flags=0 c=0
while [ $# -gt 0 ]; do
  case "$1" in
    --c) c=1; shift ;;
    --from-offset) [ $# -ge 2 ] || usage; mode=3 arg="$2"; shift 2 ;;
    --from-line) [ $# -ge 2 ] || usage; mode=4 arg="$2"; shift 2 ;;
    --resume-after) [ $# -ge 2 ] || usage; mode=5 arg="$2"; shift 2 ;;
    --resume-line-after) [ $# -ge 2 ] || usage; mode=6 arg="$2"; shift 2 ;;
    --getc) flags=$((flags | 4)); shift ;;
    --from-layer) [ $# -ge 2 ] || usage; mode=1 arg="$2"; shift 2 ;;
    --calibrate) [ $# -ge 2 ] || usage; mode=2 arg="$2"; shift 2 ;;
    --report) flags=$((flags | 2)); shift ;;
    --quiet) flags=$((flags | 1)); shift ;;
    -h|--help) usage ;;
    -*) echo "$0: unknown option $1" >&2; usage ;;
    *) [ -z "$file" ] || usage; file="$1"; shift ;;
  esac
done
case "$arg" in ''|*[!0-9]*) echo "$0: not a number: $arg" >&2; exit 2 ;; esac
if [ "$mode" = 2 ]; then
  file=/dev/null
elif [ -z "$file" ]; then
  usage
elif [ ! -f "$file" ]; then
  echo "$0: no such file: $file" >&2; exit 2
fi
size=$(stat -c %s "$file")
if [ "$size" -gt $((15 << 20)) ]; then
  echo "$0: $file is larger than the 15 MiB card region" >&2; exit 2
fi

if [ "$mode" -ge 3 ] && [ "$c" = 0 ]; then
  echo "$0: --from-offset, --from-line and --resume-* are the C example's (--c)" >&2; exit 2
fi
if [ "$c" = 1 ]; then
  elf="${GCZ_QEMU_C_ELF:-}"
  [ -n "$elf" ] || elf=$("$root/firmware/c-decode/build.sh")
else
  elf="${GCZ_QEMU_ELF:-}"
  if [ -z "$elf" ]; then
    (cd "$root/firmware" && cargo build --release --quiet -p qemu-decode) >&2
    elf="$root/firmware/target/thumbv7em-none-eabihf/release/qemu-decode"
  fi
fi

loader=(
  -device "loader,addr=0x21000000,data=0x515a4347,data-len=4"
  -device "loader,addr=0x21000004,data=$size,data-len=4"
  -device "loader,addr=0x21000008,data=$mode,data-len=4"
  -device "loader,addr=0x2100000c,data=$arg,data-len=4"
  -device "loader,addr=0x21000010,data=$flags,data-len=4"
)
if [ "$size" -gt 0 ]; then
  loader+=(-device "loader,file=$file,addr=0x21000100,force-raw=on")
fi
# (The board's Ethernet chip has no network here; QEMU's warning about it is
# dropped from stderr.)
err=$(mktemp)
trap 'rm -f "$err"' EXIT
timeout="${GCZ_QEMU_TIMEOUT:-120}"
rc=0
timeout "$timeout" qemu-system-arm -M mps2-an386 \
  -display none -monitor none -serial null \
  -icount shift=0 \
  -semihosting-config enable=on,target=native \
  -kernel "$elf" "${loader[@]}" 2>"$err" || rc=$?
grep -v 'nic lan9118.0 has no peer' "$err" >&2 || true
if [ "$rc" = 124 ]; then
  echo "$0: QEMU did not finish within ${timeout} s" >&2
fi
exit "$rc"
