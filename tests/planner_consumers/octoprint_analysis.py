"""gcz plan's G-code through OctoPrint's G-code analyser (the one OctoPrint
runs on every upload: octoprint.util.gcodeInterpreter, through its
`octoprint analysis gcode FILE` command): it must report a print time, the
filament, and a printing area inside the 220 x 220 mm bed and under its
250 mm height. The filament is checked against scripts/gcode_counts.py's
own count of the same file.

Usage: python tests/planner_consumers/octoprint_analysis.py GCZ
  [--bunny STL [--bunny-args "OPTIONS"]]   (the running Python: OctoPrint's
  venv; GCZ: the gcz binary). Plans the 30 mm cube, and the bunny, with
  the defaults (and OPTIONS).
"""

import os
import subprocess
import sys
import tempfile

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))
import gcode_counts  # noqa: E402

BED = (220.0, 220.0, 250.0)


def analyse(path):
    octoprint = os.path.join(os.path.dirname(sys.executable), "octoprint")
    p = subprocess.run([octoprint, "analysis", "gcode", path], check=True,
                       capture_output=True, text=True, timeout=1800)
    return yaml.safe_load(p.stdout.split("RESULTS:", 1)[1])


def check(gcz, out, name, args):
    subprocess.run([gcz, "plan", "-o", out] + args, check=True,
                   stdout=subprocess.DEVNULL, timeout=1800)
    path = os.path.join(out, "plan.gcode")
    r = analyse(path)
    minutes = r["total_time"]
    filament = r["extrusion_length"][0]
    area = r["printing_area"]
    assert minutes > 1, r
    assert filament > 100, r
    assert 0 <= area["minX"] and area["maxX"] <= BED[0], area
    assert 0 <= area["minY"] and area["maxY"] <= BED[1], area
    assert 0 <= area["minZ"] and area["maxZ"] <= BED[2], area
    moves, travels, retractions, net = gcode_counts.counts(path)
    # OctoPrint's is the E pushed (the most E reached), ours the net E:
    # they differ by the end's 2 mm retraction
    assert abs(filament - net) < 0.01 * filament + 3, (filament, net)
    print("%s: OctoPrint: %.1f min, %.1f mm of filament, printing area "
          "X %.1f..%.1f Y %.1f..%.1f Z %.1f..%.1f mm (bed %gx%gx%g); "
          "%d extrusion moves, %d travel moves, %d retractions"
          % (name, minutes, filament, area["minX"], area["maxX"],
             area["minY"], area["maxY"], area["minZ"], area["maxZ"],
             BED[0], BED[1], BED[2], moves, travels, retractions))


def main():
    gcz = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        check(gcz, os.path.join(tmp, "cube"), "cube30", [])
        if "--bunny" in sys.argv:
            stl = sys.argv[sys.argv.index("--bunny") + 1]
            extra = []
            if "--bunny-args" in sys.argv:
                extra = sys.argv[sys.argv.index("--bunny-args") + 1].split()
            check(gcz, os.path.join(tmp, "bunny"), "bunny",
                  ["--stl", stl] + extra)


if __name__ == "__main__":
    main()
