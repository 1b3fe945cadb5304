name: cpl_step
description: "Start-up into 20 ohm; at 0.3 s the load becomes a 500 W constant-power load (CPL), 1 kW from 0.55 s; cut-out below 50 V"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.3, .inf]]
load_w: [[0.0, 0.0], [0.3, 500.0], [0.55, 1000.0]]
load_cutout_v: 50.0
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
