#!/bin/sh
# gcz as a slicer post-processing step.
#
# PrusaSlicer, SuperSlicer and OrcaSlicer (Print settings -> Output options ->
# Post-processing scripts) run each script with the path of the G-code file
# (a temporary copy) as the last argument and the name it will be saved as in
# SLIC3R_PP_OUTPUT_NAME. Cura's "Post Processing" has no external-script
# hook; run `gcz encode FILE.gcode` on the saved file instead.
#
# This writes the .gcz beside the final output and leaves the G-code as it
# is, so the slicer still saves (or uploads) it. Set GCZ to the gcz binary if
# it is not on PATH.
set -eu
gcode="$1"
out="${SLIC3R_PP_OUTPUT_NAME:-$gcode}.gcz"
exec "${GCZ:-gcz}" encode -f -q "$gcode" -o "$out"
