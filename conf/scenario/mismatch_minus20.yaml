name: mismatch_minus20
description: "paper_load_double with true L and C 20 % below the controllers' model"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.5, 10.0]]
vin_v: [[0.0, 70.0]]
plant: {l_h: 0.008, c_f: 0.08}
initial: {vc_v: 70.0, il_a: 0.0}
