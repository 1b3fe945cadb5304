# uppaal-gym 1.0.1's DCDCBoostConverter-v0 (uppaal_gym/envs/dcdc_boost.py): its constants.
# That environment integrates its own forward-Euler model, 10 sub-steps of 5 us per 50 us step.
name: uppaal_gym
vin_v: 10.0        # vs: input voltage
l_h: 0.00045       # L: 450 uH
rl_ohm: 0.3        # RL: 300 mOhm series resistance of the inductor
c_f: 0.00022       # Co: 220 uF
fs_hz: 20000.0     # one environment step = 1 / 0.00005 s (its `scale`)
