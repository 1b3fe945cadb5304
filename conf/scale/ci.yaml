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
