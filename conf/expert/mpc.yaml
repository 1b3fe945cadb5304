# Default expert: FCS-MPC with a current-reference cost (docs/paper-notes.md section 3); it regulates.
name: mpc
horizon: 1                 # N, 1..10 (2^N sequences enumerated)
cost: current_reference    # current_reference | paper_literal
k_a_per_v: 10.0            # K: current reference per volt of error
i_bias_a: 6.5              # b: constant current bias (A)
i_max_a: 40.0              # current limit of the reference (A)
load_feedforward: false    # true: b = v^2 / (R_load Vin) instead of i_bias_a
