# Eq. (6) as the text describes it: voltage-only cost, N = 1. Documented failure: never boosts.
name: paper_literal
horizon: 1
cost: paper_literal
k_a_per_v: 10.0
i_bias_a: 6.5
i_max_a: 40.0
load_feedforward: false
