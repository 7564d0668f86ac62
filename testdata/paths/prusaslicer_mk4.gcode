; Modelled on PrusaSlicer's MK4 / MK3.5 start G-code (resources/profiles/PrusaResearch.ini):
; probing (G29 ...), then a purge whose first move descends from Z15 to Z0.2
; while extruding, and a wipe down to Z0.05 and back without extrusion.
; The motion, homing and extrusion commands are the definition's; the other
; commands and all comments are left out. Then gcz's two-layer test model.
G90
M83
G28
G1 Z30 F720
G29 P1
G29 P1 X0 Y0 W50 H20 C
G29 P3.2
G29 P3.13
G29 A
G0 X0 Y-4 Z15 F4800
G92 E0
G92 E0
G1 E2 F2400
G0 E7 X15 Z0.2 F500
G0 X25 E4 F500
G0 X35 E4 F650
G0 X45 E4 F800
G0 X48 Z0.05 F8000
G0 X51 Z0.2 F8000
G92 E0
; --- model (written for gcz's tests): a 10 mm square with a tail at z 0.2,
; --- the same at z 0.4
G92 E0
;LAYER_CHANGE
;Z:0.2
G1 Z0.2 F720
G0 X10 Y10 F6000
G1 X20 Y10 E0.40000 F1200
G1 X20 Y20 E0.40000 F1200
G1 X10 Y20 E0.40000 F1200
G1 X10 Y10 E0.40000 F1200
G1 E-0.80000 F2100
G0 X30 Y30 F6000
G1 E0.80000 F2100
G1 X35 Y30 E0.20000 F1200
;LAYER_CHANGE
;Z:0.4
G1 Z0.4 F720
G0 X10 Y10 F6000
G1 X20 Y10 E0.40000 F1200
G1 X20 Y20 E0.40000 F1200
G1 X10 Y20 E0.40000 F1200
G1 X10 Y10 E0.40000 F1200
G1 E-0.80000 F2100
G0 X30 Y30 F6000
G1 E0.80000 F2100
G1 X35 Y30 E0.20000 F1200
M104 S0
M140 S0
M107
G91
G1 Z10 F720
G90
M84
