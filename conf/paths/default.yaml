# Relative paths resolve against the project root (never against Hydra's run directory).
data_dir: data
reports_dir: reports
