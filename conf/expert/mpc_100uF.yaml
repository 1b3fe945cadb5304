# The current-reference expert tuned for plant=paper_100uF (issue 28, item 10): K = 0.1 A/V with
# load feed-forward (b = v^2 / (R_load Vin)). The default K = 10 A/V suits 100 mF; on 100 uF it
# limit-cycles. Found by a K scan with feed-forward on the three paper scenarios (0.05 ... 0.5 A/V),
# judged by the per-segment `regulates` metric: 0.08-0.12 regulate the 20 ohm segments, 0.1 with
# the smallest offset without a limit cycle. Use: plant=paper_100uF expert=mpc_100uF.
name: mpc_100uF
horizon: 1
cost: current_reference
k_a_per_v: 0.1
i_bias_a: 6.5              # unused with load_feedforward
i_max_a: 40.0
load_feedforward: true
