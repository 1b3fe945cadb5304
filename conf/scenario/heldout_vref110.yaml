name: heldout_vref110
description: "Held out: Vref 110 V from Vin 65 V, true L and C -20 % (8 mH, 80 mF); 25 ohm, 10 ohm (1210 W) at 0.4 s"
duration_s: 0.8
vref_v: [[0.0, 110.0]]
load_ohm: [[0.0, 25.0], [0.4, 10.0]]
vin_v: [[0.0, 65.0]]
plant: {l_h: 0.008, c_f: 0.08}
initial: {vc_v: 65.0, il_a: 0.0}
