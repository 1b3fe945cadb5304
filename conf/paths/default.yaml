# @package _global_
# Relative paths resolve against the project root (never against Hydra's run directory).
paths:
  data_dir: data
  reports_dir: reports
  # A data folder to take the inputs from: before the stage runs, the upstream stage folders it
  # reads and data_dir lacks are linked in from there (hard links). A scratch folder for one stage:
  #   python -m stages.evaluate paths.data_dir=/tmp/scratch paths.seed_from=data plant=paper_100uF
  seed_from: null
# A single run leaves nothing of Hydra's behind (no outputs/<date>/<time>/ with an empty log):
# each stage records its config and overrides in its own meta.json.
hydra:
  run:
    dir: .
  output_subdir: null
