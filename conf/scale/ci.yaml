# @package _global_
# Small and fast, for CI and smoke tests.
scale:
  name: ci
simulate:
  duration_s: 0.3
search:
  hidden: [2, 5, 8]
  seeds: 2
  epochs: 60
  n_jobs: 1                 # fits of tens of ms: two worker processes, each importing torch, cost more than
                            # they save (search stage 10.8 s -> 6.6 s on 2 cores); changes no result
  progress: false
models:
  br:
    epochs: 100
  mlp:
    max_iter: 300
train:
  restarts: 2
evaluate:
  scenarios: [paper_normal, paper_load_disconnect, paper_load_double]
  progress: false
dagger:                     # one short round: the stage's path, not its result (about 30 s with make long)
  rounds: 1
  episodes: 8
  eval_episodes: 8
  epochs: 100
  n_jobs: 1                 # as search.n_jobs above
  ablation:
    - [vref_v, vc_v, il_a]
    - [vref_v, vc_v, il_a, io_a]
  progress: false
export:
  closed_loop: [paper_load_double]   # the C network against numpy in closed loop: one scenario (seconds)
