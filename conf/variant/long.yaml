# @package _global_
# The paper's pipeline on the long-horizon voltage MPC (make long -> data/long, reports/long):
# there `mpc` is that expert and `ann_br` the network imitating it.
defaults:
  - override /expert: mpc_long
evaluate:
  controllers: [mpc, ann_br, ann_mlp, pi_tuned]
  scenarios: [paper_normal, paper_load_disconnect, paper_load_double]
  literal_horizons: [1, 10]   # eq. (6) at 0.05 ms and 0.5 ms spans, beside the expert's own span
report:
  tolerances:               # "the network imitates its expert": the issue's margins (others: the defaults)
    like_mpc:
      settling_time_s: [0.05, 0.0]      # within 5 % of the expert's
      overshoot_pct: [0.05, 0.0]        # within 5 % of the expert's
      steady_state_error_v: [0.0, 0.1]  # within 0.1 V of the expert's
