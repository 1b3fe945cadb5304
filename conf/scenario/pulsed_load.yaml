name: pulsed_load
description: "Pulsed load: 20 ohm base, plus a 1 kW constant-power pulse for 5 ms every 50 ms from 0.3 s (10 pulses); cut-out below 50 V"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0]]
load_w: [[0.0, 0.0], [0.3, 1000.0], [0.305, 0.0], [0.35, 1000.0], [0.355, 0.0], [0.4, 1000.0], [0.405, 0.0], [0.45, 1000.0], [0.455, 0.0], [0.5, 1000.0], [0.505, 0.0], [0.55, 1000.0], [0.555, 0.0], [0.6, 1000.0], [0.605, 0.0], [0.65, 1000.0], [0.655, 0.0], [0.7, 1000.0], [0.705, 0.0], [0.75, 1000.0], [0.755, 0.0]]
load_cutout_v: 50.0
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
