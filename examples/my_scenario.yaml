# A scenario of your own: copy this file, change it, then run controllers on it:
#   python -m boostnet.try examples/my_scenario.yaml mpc pi_tuned --out /tmp/my_scenario.png
#   make try TRY="examples/my_scenario.yaml mpc pi_tuned"
# or evaluate it with the pipeline: python -m stages.evaluate evaluate.scenarios=[examples/my_scenario.yaml] ...
# Every key and rule: docs/contract.md, section 5 (the scenario schema). Unknown keys are refused.
# Units: seconds, volts, amperes, ohms. Steps are [time_s, value] pairs, the first at t = 0.
name: my_scenario          # 1-64 letters, digits, _ . + -; a name of its own (not one in conf/scenario/)
description: "Start-up to 95 V into 20 ohm, Vref 95 -> 100 V at 0.25 s, the load doubles (10 ohm) at 0.4 s"
duration_s: 0.6            # in seconds: 0.6 s is 12 000 switching periods at 20 kHz (600 would be 12 million)
vref_v: [[0.0, 95.0], [0.25, 100.0]]   # the reference: above the input voltage (70 V) at every step
load_ohm: [[0.0, 20.0], [0.4, 10.0]]   # the load resistance; .inf is an open circuit
# Optional keys: remove the leading "# " to use one.
# vin_v: [[0.0, 70.0], [0.5, 65.0]]    # input-voltage steps (default: the plant's vin_v, 70 V)
# initial: {vc_v: 70.0, il_a: 0.0}     # the state at t = 0 (default: Vin and 0 A)
# noise: {vc_v: 0.2, il_a: 0.2}        # seeded measurement noise, standard deviations in V and A
# plant: {l_scale: 1.2, c_scale: 0.8}  # the true plant where it differs from the controllers' model
# delay_periods: 1                     # the decision made at period k is applied in period k+1
