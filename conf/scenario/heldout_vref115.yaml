name: heldout_vref115
description: "Held out: Vref 115 V from Vin 75 V, true L -20 % and C +20 % (8 mH, 120 mF); 40 ohm, 10 ohm (1322 W) at 0.4 s, 20 ohm at 0.6 s"
duration_s: 0.8
vref_v: [[0.0, 115.0]]
load_ohm: [[0.0, 40.0], [0.4, 10.0], [0.6, 20.0]]
vin_v: [[0.0, 75.0]]
plant: {l_h: 0.008, c_f: 0.12}
initial: {vc_v: 75.0, il_a: 0.0}
