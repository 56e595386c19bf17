%
(cnc-gym part library: pocket.nc -- a 30 x 30 mm pocket 2.5 mm deep in the stock's centre)
(T1: 20 mm 4-flute carbide; ramped in along X at 1:4, then a loop round the 10 mm square)
(of tool-centre positions clears it: walls at 15 mm from the centre, R10 corners)
(200 rad/s = 1910 rpm, fz 0.07 mm -> F535; the job-shop scenario's pocket job)
N10 G21 G90 G17 G94
N20 T1 M6
N30 S1910 M3
N40 G0 X20 Y20 Z22
N50 G0 Z20.5
N60 G1 X30 Z17.5 F535
N70 X20
N80 Y30
N90 X30
N100 Y20
N110 G0 Z22
N120 M5
N130 M30
%
