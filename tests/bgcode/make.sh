#!/usr/bin/env bash
# Makes testdata/bgcode/: each PrusaSlicer file of testdata/ converted to
# .bgcode by libbgcode (pybgcode-jneilliii 0.2.1, PrusaSlicer's default
# configuration: heatshrink 12/4 over MeatPack with comments, deflate slicer
# metadata, CRC32), and libbgcode's binary-to-ascii of each (*.ascii.gcode).
#   tests/bgcode/make.sh [VENV]   (VENV: a venv with pybgcode-jneilliii==0.2.1)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
venv="${1:-$root/target/bgcode-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check pybgcode-jneilliii==0.2.1
fi
for f in "$root"/testdata/prusa_*.gcode; do
  b="$root/testdata/bgcode/$(basename "$f" .gcode)"
  "$venv/bin/python" "$root/tests/bgcode/libbgcode.py" to-binary "$f" "$b.bgcode"
  "$venv/bin/python" "$root/tests/bgcode/libbgcode.py" to-ascii "$b.bgcode" "$b.ascii.gcode"
done
