; Modelled on the start and end G-code of Cura's Creality base definition
; (Ultimaker/Cura resources/definitions/creality_base.def.json): purge lines at
; Z0.28; at the end, in G91, a retract, a retract while raising Z, and a wipe.
; The motion, homing and extrusion commands are the definition's; the other
; commands and all comments are left out. Then gcz's two-layer test model.
G28
G92 E0
G1 Z2.0 F3000
G1 X10.1 Y20 Z0.28 F5000.0
G1 X10.1 Y200.0 Z0.28 F1500.0 E15
G1 X10.4 Y200.0 Z0.28 F5000.0
G1 X10.4 Y20 Z0.28 F1500.0 E30
G92 E0
G1 Z2.0 F3000
; --- model (written for gcz's tests): a 10 mm square with a tail at z 0.2,
; --- the same at z 0.4
G92 E0
;LAYER_CHANGE
;Z:0.2
G1 Z0.2 F720
G0 X10 Y10 F6000
G1 X20 Y10 E0.40000 F1200
G1 X20 Y20 E0.80000 F1200
G1 X10 Y20 E1.20000 F1200
G1 X10 Y10 E1.60000 F1200
G1 E0.80000 F2100
G0 X30 Y30 F6000
G1 E1.60000 F2100
G1 X35 Y30 E1.80000 F1200
;LAYER_CHANGE
;Z:0.4
G1 Z0.4 F720
G0 X10 Y10 F6000
G1 X20 Y10 E2.20000 F1200
G1 X20 Y20 E2.60000 F1200
G1 X10 Y20 E3.00000 F1200
G1 X10 Y10 E3.40000 F1200
G1 E2.60000 F2100
G0 X30 Y30 F6000
G1 E3.40000 F2100
G1 X35 Y30 E3.60000 F1200
G91
G1 E-2 F2700
G1 E-2 Z0.2 F2400
G1 X5 Y5 F3000
G1 Z10
G90
G1 X0 Y220
M106 S0
M104 S0
M140 S0
M84 X Y E
