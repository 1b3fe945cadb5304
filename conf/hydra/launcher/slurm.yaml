# hydra/launcher=slurm: one SLURM job per sweep point (submitit), for clusters. Adjust per cluster,
# on the command line or here, e.g. hydra.launcher.partition=cpu hydra.launcher.timeout_min=240.
# Logs: <hydra.sweep.dir>/.submitit/<job id>/. Needs `pip install hydra-submitit-launcher`.
defaults:
  - submitit_slurm
  - _self_

partition: null             # null: the cluster's default partition
account: null
qos: null
timeout_min: 120            # per job: scale=full simulate..report is ~10 min on 2 cores
nodes: 1
tasks_per_node: 1
cpus_per_task: 2            # = search.n_jobs
mem_gb: 8
array_parallelism: 64       # at most this many points at once
# The job runs `<the submitting python> -u -m submitit.core._submit` (sys.executable, e.g.
# /path/to/repo/.venv/bin/python: no activation needed) in the submitting directory, so `stages`
# and `boostnet` are imported from that checkout, with the submitting shell's environment
# (sbatch's default --export=ALL). The checkout, its .venv and hydra.sweep.dir must be on a
# filesystem the compute nodes share. setup: shell lines run before each job, e.g. `module load`.
setup:
  - export OMP_NUM_THREADS=${hydra.launcher.cpus_per_task}
