# @package _global_
# The paper's pipeline on the long-horizon voltage MPC (make long -> data/long, reports/long):
# there `mpc` is that expert and `ann_br` the network imitating it.
defaults:
  - override /expert: mpc_long
evaluate:
  controllers: [mpc, ann_br, ann_mlp, pi_tuned]
  scenarios: [paper_normal, paper_load_disconnect, paper_load_double]
  literal_horizons: [1, 10]   # eq. (6) at 0.05 ms and 0.5 ms spans, beside the expert's own span
# The long expert decides on the load (it rebuilds its maps from the load conductance at every load
# change): the network gets the measured output current io_a beside the paper's three inputs.
features: [vref_v, vc_v, il_a, io_a]
# Training data: eight draws of the training scenario, 0.375 s each (a start-up at a random load, then
# two or three load levels), every second sample kept: 30 008 samples, as many as the paper's one
# 1.5 s episode, but eight start-ups at eight loads instead of one. On the paper's one episode no
# network of 1..30 neurons (5 restarts each) met the closed-loop margins on the validation scenarios:
# each start-up was slow or overshot the current limit (docs/long-expert.md).
simulate:
  episodes: 8
  duration_s: 0.375
  stride: 2
# The grid: every size up to 8, then 10, 12, 15, 20, 25, 30 (14 sizes, the paper's range). The
# closed-loop rule ascends from 1 and stops at the first size within the margins; the offline rules
# (one-SE, best mean) pick among these. Measured at full scale: the 30-size grid took 682 s of the
# search's 1441 s (2 cores, shared), past make long's 15-minute budget.
search:
  hidden: [1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 15, 20, 25, 30]
