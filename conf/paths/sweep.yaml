# @package _global_
# paths=sweep: each Hydra job writes into its own folder, never into data/ or reports/:
#   <hydra.sweep.dir>/<the job's overrides, e.g. plant.c_f=0.08>/{data,reports,.hydra}
# (a single run without -m: hydra.run.dir). Multirun any stage, e.g.
#   python -m stages.simulate -m paths=sweep plant.c_f=0.08,0.1,0.12 hydra/launcher=joblib
# A job that is not the first stage needs its upstream artifacts: paths.seed_from=data copies
# (hard links) the upstream stage folders of that data folder into each job's empty one first.
paths:
  data_dir: ${hydra:runtime.output_dir}/data
  reports_dir: ${hydra:runtime.output_dir}/reports
  seed_from: null           # null: copy nothing (every stage of the sweep runs in the job folder)
hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}   # a single run with paths=sweep: its own folder
  output_subdir: .hydra     # each job's overrides.yaml and config.yaml: what stages.collect reads
  sweep:
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [paths, paths.seed_from, sweep]
