name: pv_sag
description: "PV-like input (open circuit 88 V, 648 W at its maximum power point) into 20 ohm from its operating point; irradiance 100 -> 80 % at 0.4 s, back at 0.6 s"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0]]
source:
  pv_iv: [[0.0, 88.0], [6.0, 84.0], [8.0, 78.0], [9.0, 72.0], [9.6, 60.0], [10.0, 0.0]]
  irradiance: [[0.0, 1.0], [0.4, 0.8], [0.6, 1.0]]
initial: {vc_v: 95.0, il_a: 5.4}   # at its operating point (a PV start-up needs a current limit)
