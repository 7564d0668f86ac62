#!/usr/bin/env bash
# Sends a small G-code file with `gcz send` to OctoPrint's VirtualPrinter
# (PyPI `octoprint`) through tests/octoprint/bridge.py, and checks that
# VirtualPrinter executed exactly the file's G-code lines, in order.
# VirtualPrinter injects its default faults: a resend request at N100, a
# resend whose re-sent line gets no answer at N105, a missing-line-number
# error at N110 and a checksum mismatch at N115; it sends "ok" after
# "Resend:" (Marlin 1.x style) and "wait" when idle.
#
# Usage: tests/octoprint/run.sh [extra gcz send options, e.g. --pipeline]
# Env: GCZ_OCTOPRINT_VENV (default /tmp/gcz-octoprint-venv), GCZ (the gcz
# binary; default: built with cargo), LINES (default 300).
set -euo pipefail
export PYTHONDONTWRITEBYTECODE=1
cd "$(dirname "$0")/../.."
VENV=${GCZ_OCTOPRINT_VENV:-/tmp/gcz-octoprint-venv}
LINES=${LINES:-300}
if ! "$VENV/bin/python" -c "import octoprint.plugins.virtual_printer.virtual" 2>/dev/null; then
    echo "installing octoprint into $VENV ..." >&2
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q octoprint
fi
if [ -z "${GCZ:-}" ]; then
    cargo build -q --bin gcz
    GCZ="${CARGO_TARGET_DIR:-target}/debug/gcz"
fi
WORK=$(mktemp -d)
trap 'kill "${BRIDGE:-}" 2>/dev/null || true; [ -n "${KEEP:-}" ] && echo "kept $WORK" >&2 || rm -rf "$WORK"' EXIT

python3 - "$WORK/part.gcode" "$LINES" <<'PY'
import sys
path, n = sys.argv[1], int(sys.argv[2])
with open(path, "w") as f:
    f.write("; gcz send test program\nG28 ; home\nG90\nM83\n")
    for i in range(n):
        if i % 25 == 0:
            f.write(f";LAYER:{i // 25}\nG1 Z{0.2 * (i // 25 + 1):.1f} F600\n")
        f.write(f"G1 X{10 + i % 100}.5 Y{20 + (i * 7) % 90} E0.0{i % 10}5 F1800 ; move {i}\n")
        if i % 40 == 0:
            f.write("\n(a paren comment)\n")
    f.write("M84 ; motors off\n")
PY

"$VENV/bin/python" tests/octoprint/bridge.py --log "$WORK/received.txt" > "$WORK/bridge.out" 2> "$WORK/bridge.err" &
BRIDGE=$!
for _ in $(seq 100); do [ -s "$WORK/bridge.out" ] && break; sleep 0.1; done
PTY=$(head -1 "$WORK/bridge.out")
[ -n "$PTY" ] || { echo "bridge did not start:" >&2; cat "$WORK/bridge.err" >&2; exit 1; }

START=$(date +%s.%N)
set +e
"$GCZ" send "$WORK/part.gcode" --port "$PTY" --timeout 1 --startup-wait 2 "$@"
RC=$?
set -e
END=$(date +%s.%N)
kill "$BRIDGE" 2>/dev/null || true
wait "$BRIDGE" 2>/dev/null || true
echo "gcz send exit status $RC, $(python3 -c "print(f'{$END - $START:.1f}')") s" >&2
[ "$RC" -eq 0 ] || exit 1

python3 - "$WORK/part.gcode" "$WORK/received.txt" <<'PY'
import re, sys
want = []
for raw in open(sys.argv[1]):
    line = re.sub(r"\([^)]*\)", "", raw.split(";", 1)[0]).strip()
    if line:
        want.append(line)
got = [l.strip() for l in open(sys.argv[2]) if l.strip()]
# Drop the sender's M105 probes (the test program has no M105 of its own).
got = [l for l in got if l != "M105"]
# With --meatpack, VirtualPrinter (no MeatPack) sees the request bytes
# (0xFF 0xFF 0xFB 0xFF 0xFF 0xF6) as one line of garbage.
got = [l for l in got if not all(c in "\ufffd\xff\xfb\xf6\xf7" for c in l)]
if got == want:
    print(f"OK: VirtualPrinter executed all {len(want)} lines in order, none twice")
    sys.exit(0)
# VirtualPrinter's "resend_with_timeout" fault (N105) marks the line as
# received but swallows the re-sent copy without executing it: no host can
# see that loss. Accept exactly that one line missing.
expect_lost = want[:104] + want[105:]
if got == expect_lost:
    print(f"OK (with VirtualPrinter's own loss): executed {len(got)} of {len(want)} lines in order, "
          f"none twice; only N105 ({want[104]!r}) is missing, which VirtualPrinter's "
          f"resend_with_timeout fault drops after acknowledging it")
    sys.exit(0)
print(f"MISMATCH: executed {len(got)}, expected {len(want)}")
for i, (g, w) in enumerate(zip(got, want)):
    if g != w:
        print(f"first difference at {i}: got {g!r}, want {w!r}")
        break
sys.exit(1)
PY
