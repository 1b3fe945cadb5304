# Table II with C = 100 uF (a plausible reading of "100 mF"; a very different plant).
name: paper_100uF
vin_v: 70.0
l_h: 0.01
rl_ohm: 0.08
c_f: 0.0001
fs_hz: 20000.0
