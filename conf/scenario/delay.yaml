name: delay
description: "paper_load_double with a one-period computation delay (decision at k applied in period k+1)"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.5, 10.0]]
vin_v: [[0.0, 70.0]]
delay_periods: 1
initial: {vc_v: 70.0, il_a: 0.0}
