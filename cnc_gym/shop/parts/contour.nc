%
(cnc-gym part library: contour.nc -- side finishing of a 46 x 46 mm boss with R8 corners)
(on the 50 x 50 mm stock: a_e 2 mm, a_p 8 mm, climb milling clockwise round the outside)
(T1: 20 mm 4-flute carbide, the tool-centre path with G40: the contour offset by 10 mm)
(250 rad/s = 2387 rpm, fz 0.05 mm -> F477; the job-shop scenario's side-finish job)
N10 G21 G90 G17 G94 G40
N20 T1 M6
N30 S2387 M3
N40 G0 X25 Y-20 Z22
N50 G0 Z12
N60 G1 Y-8 F477
N70 X10
N80 G2 X-8 Y10 I0 J18
N90 G1 Y40
N100 G2 X10 Y58 I18 J0
N110 G1 X40
N120 G2 X58 Y40 I0 J-18
N130 G1 Y10
N140 G2 X40 Y-8 I-18 J0
N150 G1 X25
N160 Y-20
N170 G0 Z22
N180 M5
N190 M30
%
