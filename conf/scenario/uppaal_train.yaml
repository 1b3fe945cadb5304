name: uppaal_train
description: "uppaal-gym DCDCBoostConverter-v0's range (plant=uppaal_gym): Vin 10 V, Vref 15 V from its reset state (15 V, 0.35 A); 20 seeded load levels of 30-200 ohm (7.5-1.125 W), one every 0.1 s; measurement noise spreads the logged states around the MPC's path"
duration_s: 2.0
vref_v: [[0.0, 15.0]]
random_load: {levels: 20, p_min_w: 1.125, p_max_w: 7.5}
vin_v: [[0.0, 10.0]]
initial: {vc_v: 15.0, il_a: 0.35}
noise: {vc_v: 0.1, il_a: 0.3}
