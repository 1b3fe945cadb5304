name: paper_load_disconnect
description: "Fig. 8: load disconnected at 0.4 s, reconnected at 0.5 s, more load (10 ohm) from 0.6 s"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.4, .inf], [0.5, 20.0], [0.6, 10.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
