name: vin_sag
description: "Input-voltage sag 70 -> 60 V at 0.4 s, recovery to 70 V at 0.6 s, 20 ohm load"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0]]
vin_v: [[0.0, 70.0], [0.4, 60.0], [0.6, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
