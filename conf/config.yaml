# boostnet: one config composed from the groups below (python -m stages.<stage> --cfg job shows it).
defaults:
  - paths: default
  - plant: paper            # plant=paper_100uF for the 100 uF variant
  - expert: mpc             # expert=paper_literal for eq. (6) as printed (never boosts)
  - controllers: default    # gains of pi_paper, pi_tuned and fixed_duty
  - _self_
  - scale: full             # scale=ci: small and fast (CI)

seed: 0                     # one integer drives every random choice

simulate:
  scenario: train           # shipped name (conf/scenario/<name>.yaml) or path to a YAML file
  duration_s: null          # null = the scenario's own duration
  progress: true

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
