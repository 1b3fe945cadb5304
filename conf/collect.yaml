# python -m stages.collect sweep_dir=<hydra.sweep.dir> [out=<folder>] [dpi=100]: gather a sweep folder.
# Relative paths resolve against the current directory (where Hydra put the sweep).
defaults:
  - _self_
  - override hydra/job_logging: none     # collect writes nothing but its outputs (no collect.log)
  - override hydra/hydra_logging: none
sweep_dir: ???              # the sweep folder (hydra.sweep.dir of the multirun)
out: null                   # null = <sweep_dir>/collect
dpi: 100
hydra:
  output_subdir: null       # collect writes nothing but its outputs
  run:
    dir: .
  job:
    chdir: false
