name: zip_mixed
description: "Mixed ZIP load: 40 ohm + 2 A + 400 W CPL from start-up, the CPL part 800 W from 0.5 s; cut-out below 50 V"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 40.0]]
load_a: [[0.0, 2.0]]
load_w: [[0.0, 400.0], [0.5, 800.0]]
load_cutout_v: 50.0
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
