name: paper_load_double
description: "Fig. 9: the load doubles (20 -> 10 ohm) at 0.5 s"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.5, 10.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
