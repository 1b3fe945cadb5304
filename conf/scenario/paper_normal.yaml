name: paper_normal
description: "Fig. 7: start-up from 70 V into a 20 ohm load, reference 95 V"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 70.0, il_a: 0.0}
