#!/usr/bin/env python3
"""Counts of a G-code file, by the same rules for any slicer's output:
extrusion moves, travel moves (X/Y moves that do not extrude), retractions
(E going back without an X/Y move) and filament (the net E pushed).

Usage: python3 scripts/gcode_counts.py FILE.gcode [...]
Prints one line per file: moves, travels, retractions, filament mm.
Understands G0/G1, G90/G91, M82/M83, G92 E; comments are ignored.
"""
import sys


def counts(path):
    rel_e = False
    rel_xyz = False
    x = y = 0.0
    e = 0.0
    filament = 0.0
    moves = travels = retractions = 0
    with open(path, "rb") as f:
        for raw in f:
            line = raw.split(b";", 1)[0].decode("ascii", "replace").strip().upper()
            if not line:
                continue
            words = line.split()
            cmd = words[0]
            if cmd == "M82":
                rel_e = False
            elif cmd == "M83":
                rel_e = True
            elif cmd == "G90":
                rel_xyz = False
            elif cmd == "G91":
                rel_xyz = True
            elif cmd == "G92":
                for w in words[1:]:
                    if w[0] == "E":
                        e = float(w[1:])
            elif cmd in ("G0", "G1"):
                args = {w[0]: float(w[1:]) for w in words[1:] if len(w) > 1 and w[0] in "XYZEF"}
                nx, ny = x, y
                if "X" in args:
                    nx = x + args["X"] if rel_xyz else args["X"]
                if "Y" in args:
                    ny = y + args["Y"] if rel_xyz else args["Y"]
                de = 0.0
                if "E" in args:
                    de = args["E"] if (rel_e or rel_xyz) else args["E"] - e
                    e = e + de if (rel_e or rel_xyz) else args["E"]
                xy = (nx, ny) != (x, y)
                if xy and de > 0:
                    moves += 1
                elif xy:
                    travels += 1
                elif de < 0:
                    retractions += 1
                filament += de
                x, y = nx, ny
    return moves, travels, retractions, filament


if __name__ == "__main__":
    for p in sys.argv[1:]:
        m, t, r, fil = counts(p)
        print(f"{p}: {m} extrusion moves, {t} travel moves, {r} retractions, {fil:.1f} mm filament")
