name: mismatch_minus20
description: "paper_load_double with true L and C 20 % below the controllers' model"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.5, 10.0]]
vin_v: [[0.0, 70.0]]
plant: {l_scale: 0.8, c_scale: 0.8}   # factors of the controllers' model (plant=...)
initial: {vc_v: 70.0, il_a: 0.0}
