; Modelled on PrusaSlicer 2.6's MINI start G-code (as recorded in the config block
; of prusa3d/libbgcode tests/data/mini_cube_b_ref.gcode): G28, G29, then the
; intro line after G1 Z0.2.
; The motion, homing and extrusion commands are the definition's; the other
; commands and all comments are left out. Then gcz's two-layer test model.
G90
M83
G28
G29
G92 E0
G1 Y-2 X179 F2400
G1 Z3 F720
G1 X170 F1000
G1 Z0.2 F720
G1 X110 E8 F900
G1 X40 E10 F700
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
