name: heldout_vref85
description: "Held out (not in any training episode): Vref 85 V, nominal L and C; 40 ohm (180 W), 5 ohm (1445 W) at 0.4 s, 10 ohm at 0.6 s"
duration_s: 0.8
vref_v: [[0.0, 85.0]]
load_ohm: [[0.0, 40.0], [0.4, 5.0], [0.6, 10.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
