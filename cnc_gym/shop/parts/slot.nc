%
(cnc-gym part library: slot.nc -- a full-width slot across the 50 x 50 mm stock, top at Z20)
(T1: the 20 mm 4-flute carbide end mill; C45: 200 rad/s = 1910 rpm, fz 0.08 mm -> F611)
(a_p 3 mm, plunged outside the stock; the job-shop scenario's slot-rough job)
N10 G21 G90 G17 G94 G40 G49 G80
N20 T1 M6
N30 S1910 M3
N40 G0 X-15 Y25 Z22
N50 G1 Z17 F611
N60 X65
N70 G0 Z22
N80 M5
N90 M30
%
