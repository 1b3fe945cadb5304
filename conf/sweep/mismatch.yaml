# @package _global_
# The shipped example sweep (`make sweep`): how the trained networks, the MPC and the tuned PI
# cope when the true L and C differ from the model the controllers were designed / trained for.
# Evaluate only, 3 x 3 points (true L, C at 0.8, 1.0, 1.2 x the model's), with the networks
# of <paths.seed_from>/train; each job in its own folder (paths=sweep), then collect:
#   python -m stages.evaluate -m +sweep=mismatch hydra/launcher=joblib paths.seed_from=data
#   python -m stages.collect sweep_dir=<hydra.sweep.dir>
# Other grids: mismatch.l_scale=0.5,1,1.5 (command-line values replace the ones below).
defaults:
  - override /paths: sweep

mismatch:
  l_scale: 1.0              # true L = l_scale x the shipped scenario's (= the model's, plant.l_h)
  c_scale: 1.0              # true C = c_scale x the shipped scenario's (= plant.c_f)

paths:
  seed_from: data           # the trained networks (train/) come from here

evaluate:
  controllers: [mpc, ann_br, ann_mlp, pi_tuned]
  # Written before each job by stages.collect.MismatchScenarios: the shipped scenario of the same
  # name with the true L and C scaled (each entry must be named after a shipped scenario).
  scenarios:
    - ${hydra:runtime.output_dir}/scenario/paper_load_double.yaml
    - ${hydra:runtime.output_dir}/scenario/paper_load_disconnect.yaml
  literal_check: false
  progress: false

hydra:
  sweep:
    dir: multirun/mismatch
  sweeper:
    params:
      mismatch.l_scale: 0.8,1.0,1.2
      mismatch.c_scale: 0.8,1.0,1.2
  callbacks:
    mismatch_scenarios:
      _target_: boostnet.pipeline.callbacks.MismatchScenarios
