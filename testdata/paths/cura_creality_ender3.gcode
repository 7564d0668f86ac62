; Modelled on the start G-code of Cura's Creality Ender-3 definition
; (Ultimaker/Cura resources/definitions/creality_ender3.def.json): two purge
; lines at Z0.3, above the 0.2 mm first layer.
; The motion, homing and extrusion commands are the definition's; the other
; commands and all comments are left out. Then gcz's two-layer test model.
G28
G92 E0
G1 Z5.0 F3000
G1 X0.1 Y20 Z0.3 F5000.0
G1 X0.1 Y200.0 Z0.3 F1500.0 E15
G1 X0.4 Y200.0 Z0.3 F5000.0
G1 X0.4 Y20 Z0.3 F1500.0 E30
G92 E0
G1 Z5.0 F3000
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
M104 S0
M140 S0
M107
G91
G1 Z10 F720
G90
M84
