#!/usr/bin/env bash
# The board decoder under QEMU (scripts/qemu-decode.sh, mps2-an386), run by
# CI: for every top-level testdata/*.gcode file encoded with
# `gcz encode --profile embedded`,
#   * the whole file decoded on the board equals the original byte for byte;
#   * a seek to every layer (at most 40 a file, spread over the file) and
#     past the last equals `gcz cat --from-layer N` (and fails where it
#     fails);
#   * the heap's peak on the board is within the documented budget;
# and damaged, truncated and foreign files exit non-zero with a message;
# the instruction count of the report is checked on a known loop.
# The same for the C program linked against gcz-core's C ABI
# (scripts/qemu-decode.sh --c): whole files line by line and byte by byte,
# a "power loss" resumed by offset and by line, seeks to layers, decoded
# offsets and lines (against gcz cat and tail), damaged files.
#   firmware/tests/qemu.sh [GCZ_BINARY]    (default target/debug/gcz)
set -uo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
gcz="${1:-$root/target/debug/gcz}"
[ -x "$gcz" ] || { echo "no gcz binary at $gcz (cargo build --bin gcz)" >&2; exit 2; }
(cd "$root/firmware" && cargo build --release --quiet -p qemu-decode) || exit 1
export GCZ_QEMU_ELF="$root/firmware/target/thumbv7em-none-eabihf/release/qemu-decode"
GCZ_QEMU_C_ELF=$("$root/firmware/c-decode/build.sh") || exit 1
export GCZ_QEMU_C_ELF
run="$root/scripts/qemu-decode.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*" >&2; }
# report FILE KEY: a number from the board's report line on stderr FILE.
report() { sed -n "s/.* $2=\([0-9]*\).*/\1/p" "$1"; }

# The timing method: 1,000,000 turns of a 2-instruction loop.
"$run" --calibrate 1000000 --report 2>"$work/cal.err"
n=$(report "$work/cal.err" insns)
if [ -n "$n" ] && [ "$n" -ge 1999960 ] && [ "$n" -le 2000040 ]; then ok; else bad "calibration: $n instructions for 2,000,000"; fi

for g in "$root"/testdata/*.gcode; do
  b=$(basename "$g" .gcode)
  z="$work/$b.gcz"
  "$gcz" encode --profile embedded "$g" -o "$z" >/dev/null 2>&1 || { bad "$b: encode"; continue; }
  if "$run" "$z" --report >"$work/out" 2>"$work/err" && cmp -s "$work/out" "$g"; then
    ok
  else
    bad "$b: whole file on the board differs from the original ($(cat "$work/err"))"
  fi
  heap=$(report "$work/err" heap_peak)
  if [ -n "$heap" ] && [ "$heap" -le 32064 ]; then ok; else bad "$b: heap peak $heap over 32,064 bytes"; fi
  echo "$b: $(stat -c %s "$g") bytes, $(grep -o 'insns=[0-9]*\|stack_peak=[0-9]*\|heap_peak=[0-9]*' "$work/err" | tr '\n' ' ')"
  layers=$("$gcz" info --json --no-blocks "$z" | python3 -c 'import json,sys; print(json.load(sys.stdin)["layers"])')
  step=$(( (layers + 39) / 40 ))
  [ "$step" -ge 1 ] || step=1
  for ((l = 1; l <= layers + 1; l += step)); do
    for layer in $l $([ $((l + step)) -gt $((layers + 1)) ] && echo $((layers)) $((layers + 1))); do
      "$gcz" cat --from-layer "$layer" "$z" >"$work/want" 2>/dev/null; wrc=$?
      "$run" "$z" --from-layer "$layer" >"$work/got" 2>"$work/err"; grc=$?
      if [ "$wrc" = 0 ]; then
        if [ "$grc" = 0 ] && cmp -s "$work/got" "$work/want"; then ok; else bad "$b: --from-layer $layer differs from gcz cat ($(cat "$work/err"))"; fi
      else
        if [ "$grc" != 0 ] && grep -q 'error:' "$work/err"; then ok; else bad "$b: --from-layer $layer: gcz cat fails, the board gave $grc"; fi
      fi
    done
  done
done

# The C program through the C ABI.
for g in "$root"/testdata/*.gcode; do
  b=$(basename "$g" .gcode)
  z="$work/$b.gcz"
  size=$(stat -c %s "$g")
  lines=$(wc -l < "$g")
  for how in "" "--getc" "--resume-after $((lines / 2))" "--resume-line-after $((lines / 3))" "--resume-after $((lines / 4)) --getc"; do
    # shellcheck disable=SC2086
    if "$run" --c "$z" $how --report >"$work/out" 2>"$work/err" && cmp -s "$work/out" "$g"; then
      ok
    else
      bad "$b: C ${how:-whole file} differs from the original ($(cat "$work/err"))"
    fi
    [ -n "$how" ] || echo "$b (C): $(grep -o 'insns=[0-9]*\|stack_peak=[0-9]*\|arena_peak=[0-9]*' "$work/err" | tr '\n' ' ')"
  done
  for n in 0 1 $((size / 3)) $((size - 1)) "$size" $((size + 1)); do
    "$run" --c "$z" --from-offset "$n" >"$work/got" 2>"$work/err"; grc=$?
    if [ "$n" -le "$size" ]; then
      tail -c +$((n + 1)) "$g" >"$work/want"
      if [ "$grc" = 0 ] && cmp -s "$work/got" "$work/want"; then ok; else bad "$b: C --from-offset $n ($(cat "$work/err"))"; fi
    elif [ "$grc" != 0 ] && grep -q 'no byte' "$work/err"; then ok; else bad "$b: C --from-offset $n past the end gave $grc"; fi
  done
  for n in 0 1 $((lines / 2)) $((lines - 1)) "$lines" $((lines + 1)); do
    "$run" --c "$z" --from-line "$n" >"$work/got" 2>"$work/err"; grc=$?
    if [ "$n" -le "$lines" ]; then
      tail -n +$((n + 1)) "$g" >"$work/want"
      if [ "$grc" = 0 ] && cmp -s "$work/got" "$work/want"; then ok; else bad "$b: C --from-line $n ($(cat "$work/err"))"; fi
    elif [ "$grc" != 0 ] && grep -q 'no line' "$work/err"; then ok; else bad "$b: C --from-line $n past the end gave $grc"; fi
  done
  layers=$("$gcz" info --json --no-blocks "$z" | python3 -c 'import json,sys; print(json.load(sys.stdin)["layers"])')
  for layer in 0 1 2 $((layers / 2)) "$layers" $((layers + 1)); do
    "$gcz" cat --from-layer "$layer" "$z" >"$work/want" 2>/dev/null; wrc=$?
    "$run" --c "$z" --from-layer "$layer" >"$work/got" 2>"$work/err"; grc=$?
    if [ "$wrc" = 0 ]; then
      if [ "$grc" = 0 ] && cmp -s "$work/got" "$work/want"; then ok; else bad "$b: C --from-layer $layer ($(cat "$work/err"))"; fi
    elif [ "$grc" != 0 ] && grep -q 'no layer' "$work/err"; then ok; else bad "$b: C --from-layer $layer: gcz cat fails, C gave $grc"; fi
  done
done

# A hostile start: a 2,000-token line in layer 0 of a Z-mode file. A layer
# seek runs the layer rule's probe over it, which holds no token list: the
# seeks come out as gcz cat's within the whole-file heap budget (Rust) and
# the arena (C).
python3 -c 'print("G28\nG1 Z0.2 F3000\nG1 " + "X1"*2000); [print(f"G1 X{i} Y{i} E{i/10:.3f}") for i in range(200)]; [print(f"G1 Z{z/5:.1f}\nG1 X1 Y{z} E1") for z in range(2, 30)]' >"$work/longtok.gcode"
"$gcz" encode --profile embedded "$work/longtok.gcode" -o "$work/longtok.gcz" >/dev/null 2>&1 || bad "longtok: encode"
for layer in 0 1 2 10 28 29; do
  "$gcz" cat --from-layer "$layer" "$work/longtok.gcz" >"$work/want" 2>/dev/null || { bad "longtok: gcz cat --from-layer $layer"; continue; }
  for prog in qemu-decode c-decode; do
    flag=(); [ "$prog" = c-decode ] && flag=(--c)
    "$run" "${flag[@]}" "$work/longtok.gcz" --from-layer "$layer" --report >"$work/got" 2>"$work/err"; grc=$?
    peak=$(report "$work/err" heap_peak)$(report "$work/err" arena_peak)
    limit=32064; [ "$prog" = c-decode ] && limit=40960
    if [ "$grc" = 0 ] && cmp -s "$work/got" "$work/want" && [ -n "$peak" ] && [ "$peak" -le "$limit" ]; then
      ok
    else
      bad "longtok ($prog): --from-layer $layer: exit $grc, peak ${peak:-?} (limit $limit), $(cat "$work/err")"
    fi
  done
done

# Damage: a flipped byte in a block, the index, a truncated file, not a
# .gcz, an empty file: non-zero and a message, never a panic or a fault.
z="$work/slic3r_pyramid.gcz"
python3 - "$z" "$work" <<'PY'
import sys
d = open(sys.argv[1], "rb").read()
w = sys.argv[2]
def put(name, b): open(f"{w}/{name}.gcz", "wb").write(b)
m = bytearray(d); m[len(d) // 3] ^= 0x10; put("block", bytes(m))
m = bytearray(d); m[len(d) - 40] ^= 0x01; put("footer", bytes(m))
put("truncated", d[: len(d) - 9])
put("cut_in_half", d[: len(d) // 2])
put("foreign", b"G28\nG1 X10 Y10\n")
put("empty", b"")
put("trailing", d + b"\0")
PY
for d in block footer truncated cut_in_half foreign empty trailing; do
  for prog in qemu-decode c-decode; do
    flag=(); [ "$prog" = c-decode ] && flag=(--c)
    "$run" "${flag[@]}" "$work/$d.gcz" >/dev/null 2>"$work/err"; rc=$?
    if [ "$rc" != 0 ] && grep -q "^$prog: error: " "$work/err" && ! grep -q 'panic\|fault\|fatal' "$work/err"; then
      ok; echo "damaged ($d, $prog): $(cat "$work/err")"
    else
      bad "damaged file ($d, $prog): exit $rc, stderr: $(cat "$work/err")"
    fi
  done
done

echo "qemu: $passed passed, $failed failed"
[ "$failed" = 0 ]
