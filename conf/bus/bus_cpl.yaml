name: bus_cpl
description: "Two converters (L 10/15 mH, C 100/80 mF, cables 50/100 mOhm, droop 0.2/0.3 ohm) feed 40 ohm beside a constant-power load that steps 500 W -> 1 kW at 0.5 s; cut-out below 50 V; start-up from 70 V / 0 A"
duration_s: 0.8
vref_v: [[0.0, 95.0]]
vin_v: [[0.0, 70.0]]
load_ohm: [[0.0, 40.0]]
load_w: [[0.0, 500.0], [0.5, 1000.0]]
load_cutout_v: 50.0
initial: {vc_v: 70.0, il_a: 0.0}
converters:
  - {cable_ohm: 0.05, droop_ohm: 0.2}
  - {l_scale: 1.5, c_scale: 0.8, cable_ohm: 0.1, droop_ohm: 0.3}
