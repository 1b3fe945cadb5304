name: cpl_startup
description: "Start-up from 70 V directly into a 1 kW constant-power load (no resistor); cut-out below 50 V"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_w: [[0.0, 1000.0]]
load_cutout_v: 50.0
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
