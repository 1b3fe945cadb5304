name: full_load
description: "Full load 1500 W (6.017 ohm at 95 V) from start-up; step from 750 W at 0.5 s"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 12.0333], [0.5, 6.01667]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
