#!/usr/bin/env python3
"""libbgcode (through pybgcode-jneilliii, PyPI) as a reference for gcz's bgcode support.

    libbgcode.py to-binary IN.gcode OUT.bgcode    # PrusaSlicer's default config
    libbgcode.py to-ascii  IN.bgcode OUT.gcode    # libbgcode's binary-to-ascii
    libbgcode.py blocks    IN.bgcode              # block table (type compression sizes), via libbgcode

Exit 0 on success, 1 with libbgcode's message on failure.
"""
import sys

import pybgcode


def convert(fn, src, dst, *args):
    fin = pybgcode.open(src, "rb")
    fout = pybgcode.open(dst, "wb")
    try:
        res = fn(fin, fout, *args)
    finally:
        pybgcode.close(fin)
        pybgcode.close(fout)
    if res != pybgcode.EResult.Success:
        sys.exit(f"libbgcode: {src}: {pybgcode.translate_result(res)}")


def blocks(src):
    f = pybgcode.open(src, "rb")
    try:
        res, header = pybgcode.get_header(f)
        print(f"version {header.version} checksum {int(header.checksum_type)}")
        while True:
            block = pybgcode.BlockHeader()
            res = pybgcode.read_next_block_header(f, header, block)
            if res != pybgcode.EResult.Success:
                break
            print(int(block.type), int(block.compression), block.uncompressed_size, block.compressed_size)
            res = pybgcode._bgcode.skip_block(f, header, block) if hasattr(pybgcode._bgcode, "skip_block") else None
            if res is None:
                break
    finally:
        pybgcode.close(f)


def main():
    cmd = sys.argv[1]
    if cmd == "to-binary":
        convert(pybgcode.from_ascii_to_binary, sys.argv[2], sys.argv[3], pybgcode.get_config())
    elif cmd == "to-ascii":
        # the second argument: verify checksums (as the bgcode tool does)
        convert(pybgcode.from_binary_to_ascii, sys.argv[2], sys.argv[3], True)
    elif cmd == "blocks":
        blocks(sys.argv[2])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
