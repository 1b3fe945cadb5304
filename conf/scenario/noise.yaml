name: noise
description: "paper_load_double with Gaussian measurement noise (0.2 V on v, 0.2 A on i; seeded)"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.5, 10.0]]
vin_v: [[0.0, 70.0]]
noise: {vc_v: 0.2, il_a: 0.2}
initial: {vc_v: 70.0, il_a: 0.0}
