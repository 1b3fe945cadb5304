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

split:
  train: 0.6                # fractions, each in (0, 1), summing to 1
  val: 0.2
  test: 0.2
  stratify: false           # true: keep the class balance in each part

features: [vref_v, vc_v, il_a]   # network inputs (the paper's three)

models:
  br:                       # Torch network trained like MATLAB trainbr
    epochs: 1000
    mu: 0.005
    mu_dec: 0.1
    mu_inc: 10.0
    mu_max: 1.0e10
    min_grad: 1.0e-7
  mlp:                      # scikit-learn MLPClassifier baseline, same size/activation/scaling
    solver: lbfgs
    max_iter: 2000
    alpha: 1.0e-4
    tol: 1.0e-6

search:
  models: [br, mlp]
  hidden: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30]
  seeds: 3                  # restarts per size (seed, seed+1, ...)
  epochs: null              # BR epoch budget in the search; null = models.br.epochs
  select_by: br             # whose validation curve picks the hidden size
  rule: one_se              # one_se: smallest size within one standard error of the best mean; best: argmax
  n_jobs: 2
  progress: true

train:
  models: [br, mlp]
  hidden: null              # null = search/selected.json
  restarts: 3               # fits per model; the best validation accuracy is kept

evaluate:
  controllers: [mpc, ann_br, ann_mlp, pi_paper, pi_tuned, fixed_duty]
  scenarios: [paper_normal, paper_load_disconnect, paper_load_double, light_load_dcm, full_load,
              vin_sag, vref_step, noise, mismatch_plus20, mismatch_minus20, delay]
  band: 0.02                # settling band (2 %)
  steady_window_s: 0.01     # steady state = the last 10 ms of each segment
  diverge_v: 1000.0         # |v| above this (or non-finite) marks a run diverged
  literal_check: true       # also run eq. (6) as printed on paper_normal (errata evidence)
  progress: true

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
