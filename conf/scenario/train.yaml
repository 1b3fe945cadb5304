name: train
description: "Training episode: 1.5 s (30 001 samples at 20 kHz), Vref 95 V, 10 seeded load levels, one drawn from each 150 W bin of 0-1500 W"
duration_s: 1.5
vref_v: [[0.0, 95.0]]
random_load: {levels: 10, p_min_w: 0.0, p_max_w: 1500.0}
initial: {vc_v: 70.0, il_a: 0.0}
