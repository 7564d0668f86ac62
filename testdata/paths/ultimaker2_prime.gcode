; Modelled on an Ultimaker 2 USB start G-code (Cura's UM2 heat-up and priming
; commands, as in Alex9779/Ultimaker2-Settings start_usb.gcode): a prime in the
; air at Z20 (extrusion without X/Y), then extrusion at Z0.3.
; The motion, homing and extrusion commands are the definition's; the other
; commands and all comments are left out. Then gcz's two-layer test model.
G28
G1 F12000 X5 Y10
G1 F2400 Z20
G92 E0
G1 F500 E20
G92 E0
G1 F50 E5
G1 F2400 X5 Y50 Z0.3
G92 E0
G1 F225 Y65 E1
G92 E0
G1 F2100 Y80 E1
G92 E0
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
