name: select_open_reconnect
description: "Validation (closed-loop selection only, never scored by the report): start-up into 25 ohm, open circuit at 0.25 s, reconnected at 0.35 s, 16 ohm from 0.45 s"
duration_s: 0.55
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 25.0], [0.25, .inf], [0.35, 25.0], [0.45, 16.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
