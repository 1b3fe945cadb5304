name: light_load_dcm
description: "Light load in discontinuous conduction: 40 W (225 ohm), 20 W (450 ohm) from 0.5 s"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 225.0], [0.5, 450.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
