%
(cnc-gym part library: face.nc -- face milling the 50 x 50 mm stock top by 1 mm)
(T1: 20 mm 4-flute carbide; zig-zag at 15 mm stepover, every reversal outside the stock)
(1910 rpm, fz 0.08 mm -> F611; a_p 1 mm, a_e up to 15 mm)
N10 G21 G90 G17 G94
N20 T1 M6
N30 S1910 M3 M8
N40 G0 X-15 Y5 Z22
N50 G1 Z19 F611
N60 X65
N70 Y20
N80 X-15
N90 Y35
N100 X65
N110 Y45
N120 X-15
N130 G0 Z22
N140 M9 M5
N150 M30
%
