name: heldout_vref_steps
description: "Held out: reference steps 85 -> 100 V at 0.3 s -> 115 V at 0.55 s -> 100 V at 0.8 s (ends 1.2 s), 15 ohm, true L +20 % and C -20 % (12 mH, 80 mF)"
duration_s: 1.2
vref_v: [[0.0, 85.0], [0.3, 100.0], [0.55, 115.0], [0.8, 100.0]]
load_ohm: [[0.0, 15.0]]
vin_v: [[0.0, 70.0]]
plant: {l_h: 0.012, c_f: 0.08}
initial: {vc_v: 70.0, il_a: 0.0}
