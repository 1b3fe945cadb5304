# Table II of the paper as printed: C = 100 mF.
name: paper
vin_v: 70.0        # nominal input voltage (scenarios may schedule their own)
l_h: 0.01          # 10 mH
rl_ohm: 0.08       # 80 mOhm series (damping) resistance of the inductor
c_f: 0.1           # 100 mF as printed
fs_hz: 20000.0     # switching = sampling frequency, T = 50 us
