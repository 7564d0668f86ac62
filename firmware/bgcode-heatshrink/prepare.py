"""Prepares the bgcode side of the comparison (scripts/qemu-bgcode-heatshrink.sh).

    prepare.py FILE.gcode OUT_DIR

Converts FILE.gcode to Prusa's binary G-code with libbgcode's Python
binding (pybgcode, its default configuration: G-code blocks heatshrink
window 12 / lookahead 4 over MeatPack with comments), then writes for the
board:
  OUT_DIR/blocks.bin  the G-code blocks' compressed payloads:
                      u32 count, then per block u32 compressed size,
                      u32 decompressed size, the payload
  OUT_DIR/want.bin    what heatshrink gives back for them (MeatPack bytes),
                      decompressed on the host by the heatshrink2 package
and prints the sizes as KEY=VALUE.
"""
import os
import struct
import sys

import heatshrink2
import pybgcode

src, out = sys.argv[1], sys.argv[2]
bg = os.path.join(out, "file.bgcode")
fi = pybgcode.open(src, "r")
fo = pybgcode.open(bg, "wb")
res = pybgcode.from_ascii_to_binary(fi, fo, pybgcode.get_config())
pybgcode.close(fi)
pybgcode.close(fo)
if str(res) != "EResult.Success":
    sys.exit(f"prepare.py: pybgcode could not convert {src}: {res}")

d = open(bg, "rb").read()
assert d[:4] == b"GCDE", "not a bgcode file"
checksum = struct.unpack_from("<H", d, 8)[0]
at = 10
blocks, want = [], []
while at < len(d):
    btype, comp, usize = struct.unpack_from("<HHI", d, at)
    at += 8
    csize = usize
    if comp != 0:
        csize = struct.unpack_from("<I", d, at)[0]
        at += 4
    params = 6 if btype == 5 else 2
    at += params
    data = d[at : at + csize]
    at += csize + (4 if checksum == 1 else 0)
    if btype == 1:
        if comp != 3:
            sys.exit(f"prepare.py: a G-code block with compression {comp}, not heatshrink 12/4")
        raw = heatshrink2.decompress(data, window_sz2=12, lookahead_sz2=4)
        if len(raw) != usize:
            sys.exit("prepare.py: heatshrink2 gave another size than the block header")
        blocks.append((data, usize))
        want.append(raw)
with open(os.path.join(out, "blocks.bin"), "wb") as f:
    f.write(struct.pack("<I", len(blocks)))
    for data, usize in blocks:
        f.write(struct.pack("<II", len(data), usize))
        f.write(data)
open(os.path.join(out, "want.bin"), "wb").write(b"".join(want))
print(f"gcode={os.path.getsize(src)} bgcode={len(d)} gcode_blocks={len(blocks)} "
      f"compressed={sum(len(b) for b, _ in blocks)} meatpack={sum(len(w) for w in want)}")
