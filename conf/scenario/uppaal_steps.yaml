name: uppaal_steps
description: "uppaal-gym DCDCBoostConverter-v0's range (plant=uppaal_gym): Vin 10 V, Vref 15 V from 15 V, 0.35 A; load 73 ohm, 30 ohm at 0.1 s, 200 ohm at 0.2 s, 73 ohm at 0.3 s"
duration_s: 0.4
vref_v: [[0.0, 15.0]]
load_ohm: [[0.0, 73.0], [0.1, 30.0], [0.2, 200.0], [0.3, 73.0]]
vin_v: [[0.0, 10.0]]
initial: {vc_v: 15.0, il_a: 0.35}
