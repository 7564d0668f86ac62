#!/usr/bin/env python3
"""gcz's bgcode support checked against libbgcode (pybgcode-jneilliii).

    check.py GCZ VENV_PYTHON  (run by .ci/run with the venv's python)

For every testdata/bgcode/*.bgcode and the corpus's mini_cube_b.bgcode:
- libbgcode's binary-to-ascii equals `gcz convert` to .gcode and
  `gcz decode --to gcode` of the .gcz (byte for byte);
- `gcz decode` of the .gcz gives the .bgcode back byte for byte.
For every testdata/prusa_*.gcode:
- `gcz convert` to .bgcode gives a file libbgcode reads (binary-to-ascii
  with checksum verification succeeds), and libbgcode's .bgcode of the
  same G-code comes back from gcz byte for byte;
- gcz's heatshrink 12/4 (in the .bgcode it writes) agrees with heatshrink2
  (the C library).
For two of them converted by libbgcode with every G-code compression (none,
deflate, heatshrink 11/4, 12/4) and encoding (none, MeatPack, MeatPack
with comments), and the metadata deflated, without checksums:
- gcz rebuilds every block and gives the file back byte for byte, and its
  binary-to-ascii equals libbgcode's.
Prints "N passed, M failed".
"""
import os
import struct
import subprocess
import sys
import tempfile

import heatshrink2
import pybgcode

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GCZ = sys.argv[1]
passed = failed = 0


def ok(cond, what):
    global passed, failed
    if cond:
        passed += 1
    else:
        failed += 1
        print("FAILED:", what)


def gcz(*args):
    return subprocess.run([GCZ, *args], capture_output=True)


def libbgcode(fn, src, dst, *extra):
    fin = pybgcode.open(src, "rb")
    fout = pybgcode.open(dst, "wb")
    try:
        res = fn(fin, fout, *extra)
    finally:
        pybgcode.close(fin)
        pybgcode.close(fout)
    return res == pybgcode.EResult.Success


def blocks(path):
    b = open(path, "rb").read()
    pos = 10
    while pos < len(b):
        t, c, us = struct.unpack_from("<HHI", b, pos)
        h, cs = (12, struct.unpack_from("<I", b, pos + 8)[0]) if c else (8, us)
        pl = 6 if t == 5 else 2
        yield t, c, b[pos + h + pl: pos + h + pl + cs]
        pos += h + pl + cs + 4


def main():
    tmp = tempfile.mkdtemp()
    bgs = sorted(os.path.join(ROOT, "testdata/bgcode", f) for f in os.listdir(os.path.join(ROOT, "testdata/bgcode")) if f.endswith(".bgcode"))
    corpus = os.path.join(ROOT, "..", "shared/corpus/public/prusa3d__libbgcode/tests_data_mini_cube_b.bgcode")
    if os.path.exists(corpus):
        bgs.append(corpus)
    elif os.environ.get("GCZ_REQUIRE_CORPUS") == "1":
        ok(False, "corpus mini_cube_b.bgcode missing")
    for bg in bgs:
        name = os.path.basename(bg)
        ref = os.path.join(tmp, name + ".ref.gcode")
        ok(libbgcode(pybgcode.from_binary_to_ascii, bg, ref, True), f"libbgcode reads {name}")
        conv = os.path.join(tmp, name + ".gcz-convert.gcode")
        r = gcz("convert", bg, "-o", conv, "-f")
        ok(r.returncode == 0 and open(conv, "rb").read() == open(ref, "rb").read(), f"gcz convert {name} = libbgcode binary-to-ascii")
        gz = os.path.join(tmp, name + ".gcz")
        r = gcz("encode", "-q", "-f", bg, "-o", gz)
        ok(r.returncode == 0, f"gcz encode {name}")
        r = gcz("decode", gz, "-o", "-")
        ok(r.returncode == 0 and r.stdout == open(bg, "rb").read(), f"gcz decode {name} gives the .bgcode back")
        r = gcz("decode", "--to", "gcode", gz, "-o", "-")
        ok(r.returncode == 0 and r.stdout == open(ref, "rb").read(), f"gcz decode --to gcode {name} = libbgcode")
    for f in sorted(os.listdir(os.path.join(ROOT, "testdata"))):
        if not (f.startswith("prusa_") and f.endswith(".gcode")):
            continue
        src = os.path.join(ROOT, "testdata", f)
        mine = os.path.join(tmp, f + ".gcz.bgcode")
        r = gcz("convert", src, "-o", mine, "-f")
        ok(r.returncode == 0, f"gcz convert {f} to .bgcode")
        back = os.path.join(tmp, f + ".back.gcode")
        ok(libbgcode(pybgcode.from_binary_to_ascii, mine, back, True), f"libbgcode reads gcz's .bgcode of {f}")
        for t, c, data in blocks(mine):
            if c in (2, 3):
                w = 11 if c == 2 else 12
                raw = heatshrink2.decompress(data, window_sz2=w, lookahead_sz2=4)
                ok(heatshrink2.compress(raw, window_sz2=w, lookahead_sz2=4) == data, f"heatshrink {w}/4 of {f} = heatshrink2")
        theirs = os.path.join(tmp, f + ".libbgcode.bgcode")
        ok(libbgcode(pybgcode.from_ascii_to_binary, src, theirs, pybgcode.get_config()), f"libbgcode converts {f}")
        gz = theirs + ".gcz"
        r = gcz("encode", "-f", theirs, "-o", gz)
        ok(r.returncode == 0 and b"every block rebuilds" in r.stderr, f"every block of libbgcode's {f} rebuilds: {r.stderr!r}")
        r = gcz("decode", gz, "-o", "-")
        ok(r.returncode == 0 and r.stdout == open(theirs, "rb").read(), f"libbgcode's {f} comes back byte for byte")
    C = pybgcode.CompressionType
    E = pybgcode._bgcode.GCodeEncodingType
    for f in ["prusa_hexnut_relE.gcode", "prusa_torus_gyroid.gcode"]:
        src = os.path.join(ROOT, "testdata", f)
        for comp in [C.none, C.Deflate, C.Heatshrink_11_4, C.Heatshrink_12_4]:
            for enc in [E.none, E.MeatPack, E.MeatPackComments]:
                for crc in [True, False]:
                    cfg = pybgcode.get_config()
                    cfg.compression.gcode = comp
                    cfg.gcode_encoding = enc
                    if not crc:
                        cfg.checksum = pybgcode._bgcode.ChecksumType.none
                        cfg.compression.printer_metadata = C.Deflate
                        cfg.compression.file_metadata = C.Heatshrink_11_4
                    what = f"{f} {comp} {enc} crc={crc}"
                    bg = os.path.join(tmp, "cfg.bgcode")
                    if not libbgcode(pybgcode.from_ascii_to_binary, src, bg, cfg):
                        ok(False, f"libbgcode converts {what}")
                        continue
                    r = gcz("encode", "-f", bg, "-o", bg + ".gcz")
                    ok(r.returncode == 0 and b"every block rebuilds" in r.stderr, f"every block rebuilds: {what}: {r.stderr!r}")
                    r = gcz("decode", bg + ".gcz", "-o", "-")
                    ok(r.returncode == 0 and r.stdout == open(bg, "rb").read(), f"byte for byte: {what}")
                    ref = bg + ".ref.gcode"
                    if libbgcode(pybgcode.from_binary_to_ascii, bg, ref, crc):
                        r = gcz("convert", bg, "-o", "-")
                        ok(r.returncode == 0 and r.stdout == open(ref, "rb").read(), f"binary-to-ascii: {what}")
                    else:
                        ok(False, f"libbgcode reads back {what}")
    print(f"{passed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


main()
