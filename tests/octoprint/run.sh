#!/usr/bin/env bash
# Sends a G-code file with `gcz send` to OctoPrint's VirtualPrinter (PyPI
# `octoprint`) through tests/octoprint/bridge.py, with one of
# VirtualPrinter's fault modes, and checks that VirtualPrinter executed
# exactly the file's G-code lines, in order, none twice.
#
# Usage: tests/octoprint/run.sh MODE [extra gcz send options, e.g. --pipeline]
# MODE (each a fault a Marlin host can survive):
#   resend                 "Resend: N" for a line it received fine (N20, N60)
#   missing_lineno         "Error:No Line Number with checksum", no resend,
#                          the line dropped (N30, N70)
#   checksum_mismatch      a checksum error and resend (N40, N80)
#   resend_ratio           a checksum error on every 10th line received, with
#                          the bridge's --fix-resend-ratio: as shipped,
#                          VirtualPrinter asks for the line after the one it
#                          dropped (see bridge.py), a loss no host can see
#   sendBusy               "busy:processing" during M109/M190/G4 (the file
#                          then has them, and the run checks busy came)
#   okBeforeCommandOutput  "ok" before a command's output
#   forceChecksum          lines without a checksum refused (the sender's
#                          unnumbered M105 probes among them)
#   defaults               VirtualPrinter's default errors, without
#                          resend_with_timeout (see below)
# VirtualPrinter always says "wait" when idle (1 s) and "ok" after
# "Resend:".
#
# Left out: VirtualPrinter's resend_with_timeout fault. It asks for line N
# again, marks N as received, and then drops the re-sent copy without
# executing or answering it; after the host's timeout probe it goes on with
# N+1 as if N had run. No Marlin host can see that loss (the firmware's own
# line numbering says all is well), so a run with it cannot be exact.
#
# Env: GCZ_OCTOPRINT_VENV (default target/ci-octoprint-venv; created with
# the pinned OctoPrint if absent), GCZ (the gcz binary; default: built with
# cargo), LINES (default 150), RUN_TIMEOUT (seconds, default 60), KEEP=1 to
# keep the work directory.
set -euo pipefail
export PYTHONDONTWRITEBYTECODE=1
cd "$(dirname "$0")/../.."
OCTOPRINT=octoprint==1.11.8
MODE=${1:?usage: tests/octoprint/run.sh MODE [gcz send options]}
shift
VENV=${GCZ_OCTOPRINT_VENV:-$PWD/target/ci-octoprint-venv}
LINES=${LINES:-150}
RUN_TIMEOUT=${RUN_TIMEOUT:-60}

HEAT=0
case "$MODE" in
  resend)                SET=(--set 'simulated_errors=["20:resend", "60:resend"]') ;;
  missing_lineno)        SET=(--set 'simulated_errors=["30:missing_lineno", "70:missing_lineno"]') ;;
  checksum_mismatch)     SET=(--set 'simulated_errors=["40:checksum_mismatch", "80:checksum_mismatch"]') ;;
  resend_ratio)          SET=(--set 'simulated_errors=[]' --set 'resend_ratio=10' --fix-resend-ratio) ;;
  sendBusy)              SET=(--set 'simulated_errors=[]' --set 'sendBusy=true' --set 'busyInterval=0.3'); HEAT=1 ;;
  okBeforeCommandOutput) SET=(--set 'simulated_errors=[]' --set 'okBeforeCommandOutput=true') ;;
  forceChecksum)         SET=(--set 'simulated_errors=[]' --set 'forceChecksum=true') ;;
  defaults)              SET=(--set 'simulated_errors=["100:resend", "110:missing_lineno", "115:checksum_mismatch"]') ;;
  *) echo "unknown mode $MODE" >&2; exit 2 ;;
esac

if ! "$VENV/bin/python" -c "import octoprint.plugins.virtual_printer.virtual" 2>/dev/null; then
    echo "installing $OCTOPRINT into $VENV ..." >&2
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --disable-pip-version-check "$OCTOPRINT"
fi
if [ -z "${GCZ:-}" ]; then
    cargo build -q --bin gcz
    GCZ="${CARGO_TARGET_DIR:-target}/debug/gcz"
fi
WORK=$(mktemp -d)
trap 'kill "${BRIDGE:-}" 2>/dev/null || true; [ -n "${KEEP:-}" ] && echo "kept $WORK" >&2 || rm -rf "$WORK"' EXIT

python3 - "$WORK/part.gcode" "$LINES" "$HEAT" <<'PY'
import sys
path, n, heat = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1"
with open(path, "w") as f:
    f.write("; gcz send test program\nG28 ; home\nG90\nM83\n")
    if heat:
        # VirtualPrinter heats ~10 degrees a second: a few seconds of
        # heat-up (and busy), and two dwells.
        f.write("M140 S30\nM104 S40\nM190 S30 ; bed\nM109 S40 ; nozzle\nG4 P1200\n")
    for i in range(n):
        if i % 25 == 0:
            f.write(f";LAYER:{i // 25}\nG1 Z{0.2 * (i // 25 + 1):.1f} F600\n")
        f.write(f"G1 X{10 + i % 100}.5 Y{20 + (i * 7) % 90} E0.0{i % 10}5 F1800 ; move {i}\n")
        if i % 40 == 0:
            f.write("\n(a paren comment)\n")
        if heat and i == n // 2:
            f.write("G4 S1\n")
    f.write("M84 ; motors off\n")
PY

"$VENV/bin/python" tests/octoprint/bridge.py --log "$WORK/received.txt" \
    --printer-log "$WORK/printer.txt" "${SET[@]}" > "$WORK/bridge.out" 2> "$WORK/bridge.err" &
BRIDGE=$!
for _ in $(seq 100); do [ -s "$WORK/bridge.out" ] && break; sleep 0.1; done
PTY=$(head -1 "$WORK/bridge.out")
[ -n "$PTY" ] || { echo "bridge did not start:" >&2; cat "$WORK/bridge.err" >&2; exit 1; }

START=$(date +%s.%N)
set +e
timeout "$RUN_TIMEOUT" "$GCZ" send "$WORK/part.gcode" --port "$PTY" --timeout 1 --startup-wait 2 \
    --stall-timeout 20 "$@" 2> "$WORK/gcz.err"
RC=$?
set -e
END=$(date +%s.%N)
kill "$BRIDGE" 2>/dev/null || true
wait "$BRIDGE" 2>/dev/null || true
SECS=$(python3 -c "print(f'{$END - $START:.1f}')")
if [ "$RC" -ne 0 ]; then
    echo "FAIL $MODE $*: gcz send exit status $RC after $SECS s" >&2
    tail -n 5 "$WORK/gcz.err" >&2
    exit 1
fi
if [ "$HEAT" = 1 ] && ! grep -q "busy" "$WORK/printer.txt"; then
    echo "FAIL $MODE: VirtualPrinter never said busy" >&2
    exit 1
fi

python3 - "$WORK/part.gcode" "$WORK/received.txt" "$MODE $* ($SECS s, $(tail -n 1 "$WORK/gcz.err"))" <<'PY'
import re, sys
want = []
for raw in open(sys.argv[1]):
    line = re.sub(r"\([^)]*\)", "", raw.split(";", 1)[0]).strip()
    if line:
        want.append(line)
got = [l.strip() for l in open(sys.argv[2]) if l.strip()]
# Drop the sender's M105 probes (the test program has no M105 of its own).
got = [l for l in got if l != "M105"]
if got == want:
    print(f"OK {sys.argv[3]}: VirtualPrinter executed all {len(want)} lines in order, none twice")
    sys.exit(0)
print(f"FAIL {sys.argv[3]}: executed {len(got)}, expected {len(want)}")
for i, (g, w) in enumerate(zip(got, want)):
    if g != w:
        print(f"first difference at {i}: got {g!r}, want {w!r}")
        break
sys.exit(1)
PY
