# Long-horizon direct voltage MPC (boostnet/controllers/mpc_long.py): the paper's voltage cost
# over a span long enough for the converter's non-minimum-phase response (~1 ms), by move blocking.
# The cheapest configuration of the expert study that regulates 100 mF (python -m bench.expert_study;
# bench/results/expert_study.md, docs/long-expert.md).
name: mpc_long
horizon: 8                 # moves N: 2^N sequences per decision
blocking: [1, 25]          # periods per move: first 1, then 25 each (the last entry repeats): span 176 T = 8.8 ms
cost: voltage              # J = sum over block ends j: n_j (w_v (Vref - v)^2 + w_i (i_ref - i)^2) + w_sw * (switch changes)
weight_by_length: true     # each block's tracking terms x its length in periods (the cost's integral over the span)
w_v: 1.0                   # 1/V^2
w_i: 0.0                   # 1/A^2: current-reference term, i_ref = clip(K (Vref - v) + b, 0, i_max_a)
w_sw: 1.0                  # per change of the switch inside the sequence (V^2-equivalent)
k_a_per_v: 10.0            # K of the current-reference term
i_bias_a: 6.5              # b of the current-reference term (A)
i_max_a: 40.0              # clip of the current reference (A)
load_feedforward: false    # b = v^2 / (R_load Vin) instead of i_bias_a
i_limit_a: 40.0            # hard constraint: no sequence may exceed it at a block end (null: none)
search: bnb                # bnb: depth-first branch and bound in C (same decision) | enumerate: numpy, batched
