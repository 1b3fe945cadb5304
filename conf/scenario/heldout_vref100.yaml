name: heldout_vref100
description: "Held out: Vref 100 V, true L and C +20 % (12 mH, 120 mF) against the controllers' model; 20 ohm, 8 ohm (1250 W) at 0.4 s"
duration_s: 0.8
vref_v: [[0.0, 100.0]]
load_ohm: [[0.0, 20.0], [0.4, 8.0]]
vin_v: [[0.0, 70.0]]
plant: {l_h: 0.012, c_f: 0.12}
initial: {vc_v: 70.0, il_a: 0.0}
