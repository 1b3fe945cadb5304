name: select_startup_heavy
description: "Validation (closed-loop selection only, never scored by the report): start-up from 70 V into 12 ohm, then 30 ohm from 0.25 s"
duration_s: 0.45
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 12.0], [0.25, 30.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
