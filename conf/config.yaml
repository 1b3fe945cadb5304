# boostnet: one config composed from the groups below (python -m stages.<stage> --cfg job shows it).
defaults:
  - paths: default
  - plant: paper            # plant=paper_100uF for the 100 uF variant
  - expert: mpc             # expert=paper_literal for eq. (6) as printed (never boosts)
  - controllers: default    # gains of pi_paper, pi_tuned and fixed_duty
  - dagger: default         # stages/dagger.py (only with dataset=general)
  - _self_
  - dataset: paper          # dataset=general (make general): many randomised episodes; sets expert/features/...
  - variant: null           # variant=long (make long): the paper's pipeline on expert=mpc_long
  - scale: full             # scale=ci: small and fast (CI)
  - override hydra/job_logging: none   # the stages print; Hydra's per-run log file stayed empty

seed: 0                     # one integer drives every random choice

simulate:
  scenario: train           # shipped name (conf/scenario/<name>.yaml) or path to a YAML file
  duration_s: null          # null = the scenario's own duration (of each episode)
  episodes: 1               # the paper: one episode; more: that many draws of the scenario's random loads,
                            # one after the other from the seed's stream, each from the scenario's initial state
  stride: 1                 # keep every stride-th sample of each episode (1: every switching period, as the paper)
  progress: true

split:
  train: 0.6                # fractions, each in (0, 1), summing to 1
  val: 0.2
  test: 0.2
  stratify: false           # true: keep the class balance in each part (random only)
  method: random            # random | blocked (time blocks: train first, then val, test last)

features: [vref_v, vc_v, il_a]   # network inputs (the paper's three)

models:
  br:                       # Torch network trained like MATLAB trainbr
    epochs: 1000
    mu: 0.005
    mu_dec: 0.1
    mu_inc: 10.0
    mu_max: 1.0e10
    min_grad: 1.0e-7
    remove_constant: true   # MATLAB's removeconstantrows before mapminmax (false: keep constant inputs)
    min_grad_on: data       # data: MATLAB's recorded gradient 2||J'e|| | objective: ||dF/dtheta||
  mlp:                      # scikit-learn MLPClassifier baseline, same size/activation/scaling
    solver: lbfgs
    max_iter: 2000
    alpha: 1.0e-4
    tol: 1.0e-6

search:
  models: [br, mlp]
  hidden: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30]
  seeds: 3                  # restarts per size (seed, seed+1, ...)
  epochs: 300               # per-fit budget in the search, both models (BR LM epochs, MLP max_iter); null = models.*.
                            # Measured: full grid 235 s on 2 idle cores; 1000 would take > 12 min
  select_by: br             # whose networks pick the hidden size
  rule: closed_loop         # closed_loop: the smallest size whose best single restart (train.restarts fits at the
                            # training budget, models.*) meets imitation.margins on imitation.scenarios;
                            # one_se: smallest size within one standard error of the best mean val accuracy;
                            # best: the best mean val accuracy (the paper's criterion). All three are reported.
  per_model: true           # each model's size by the same rule on its own candidates (the MLP baseline is
                            # not handed BR's size); false: every model at select_by's size
  n_jobs: 2
  progress: true

train:
  models: [br, mlp]
  hidden: null              # null = search/selected.json
  restarts: 5               # fits per model (seeds seed .. seed+4): the replicate table of the report
  select: closed_loop       # which restart is kept: closed_loop (within imitation.margins, the smallest worst use) |
                            # val_accuracy | evidence (BR's log evidence) | first (MATLAB: one initialisation)

imitation:                  # "the network performs like its expert", judged in closed loop (boostnet.imitation)
  # Validation scenarios of the closed-loop selection: start-ups at three loads, load steps both ways,
  # an open circuit and a reconnect; disjoint from every scenario the report scores.
  scenarios: [conf/scenario/select/startup_light.yaml, conf/scenario/select/startup_heavy.yaml,
              conf/scenario/select/open_reconnect.yaml]
  margins:                  # per segment, network against expert; fixed before any result was seen
    settling_rel: 0.05      # settling time <= expert's x 1.05 + settling_abs_s
    settling_abs_s: 0.001   # ... + 1 ms (20 periods: a step the expert rides out inside the band)
    sse_v: 0.1              # |steady-state error - expert's| <= 0.1 V
    overshoot_pt: 0.5       # overshoot and undershoot <= expert's + 0.5 pt of Vref
    peak_il_rel: 0.05       # peak inductor current <= min(expert's x 1.05, max(i_max_a, expert's)) + peak_il_abs_a
    peak_il_abs_a: 1.0      # (the expert's own start-up peak is 40.23 A: one period's ripple above its 40 A clip)
    i_max_a: 40.0

evaluate:
  controllers: [mpc, ann_br, ann_mlp, pi_paper, pi_tuned, fixed_duty]
  scenarios: [paper_normal, paper_load_disconnect, paper_load_double, light_load_dcm, full_load,
              vin_sag, vref_step, noise, mismatch_plus20, mismatch_minus20, delay,
              cpl_step, zip_mixed, pulsed_load, pv_sag, cpl_startup]   # the last five: DC-microgrid loads and sources
  band: 0.02                # settling band (2 %)
  steady_window_s: 0.01     # steady state = the last 10 ms of each segment
  osc_window_s: 0.2         # limit cycles: ripple, period, "regulates" over the last 200 ms (at most half the segment)
  diverge_v: 1000.0         # |v| above this (or non-finite) marks a run diverged
  literal_check: true       # also run eq. (6) as printed on paper_normal (errata evidence)
  literal_horizons: [1]     # ... at these horizons N (full enumeration; variant=long adds N = 10, a 0.5 ms span)
  progress: true

report:
  clip_v_factor: 1.3        # trace plots: y-range capped at 1.3 x Vref (off-scale runs are named)
  clip_i_factor: 1.5        # ... and 1.5 x the median controller's peak current
  zoom_pre_s: 0.02          # zoom panels: 20 ms before each event
  zoom_post_s: 0.1          # ... to 100 ms after it
  zoom_clip: 0.02           # zoom y-range +/- 2 % of Vref
  dpi: 100
  max_html_bytes: 2000000   # report.html must stay under 2 MB
  decision_load_ohm: 20.0   # decision map: load assumed by the MPC
  decision_grid: 240        # decision map: grid points per axis
  # The verdicts' stated acceptance margins (boostnet.report.claims.TOLERANCES is this mapping;
  # override one as report.tolerances.<key>=<value>; each is a finite number >= 0).
  tolerances:
    accuracy_pt: 0.5        # reproduced if test accuracy >= the paper's accuracy - this (points)
    # minority-class share within this many points: 4 sd of the sampling noise of a share near
    # 25 % over 30 001 samples (sd 0.25 pt); a larger gap is a different data set, not noise
    class_share_pt: 1.0
    split_pt: 0.5           # each split share within this many points
    settle_ms: 10.0         # |settling time - the paper's 20 ms| <= this
    # "no transient" / "no distortion" at a load change: the segment's transient_pct (how far v leaves
    # the span from its start to its own final value: a permanent droop is no transient) <= this % of
    # Vref, it settles to that final value and shows no limit cycle. Origin: Figs. 8-9 are not in the
    # source, so no figure resolution can be read; 1 % of Vref (0.95 V) is half the +/-2 % band
    transient_pct: 1.0
    # "keeping track of the reference value" (Sec. IV, Fig. 8) after a load change: |steady-state
    # error| <= this % of Vref (0.475 V at 95 V: a quarter of the +/-2 % band, for the same reason)
    offset_pct: 0.5
    # a verdict whose measured value lies within this share of its rule's margin from the boundary
    # says so in its reason (it would flip on a small change of the data)
    fragile_share: 0.1
    current_rel: 0.05       # reconnect current within 5 % of the paper's 4.9 A
    # ... and carried by the inductor: Vref i_out / (Vin i_L) at least this (the converter's losses
    # at 4.75 A are ~1 %; a controller holding v with an absurd inductor current fails it)
    efficiency_min: 0.5
    # PI overshoot exceeds the ANN's by at least this (points of Vref): the paper's Fig. 9 is not in
    # the source, so no figure resolution can be read; 1 pt (0.95 V) is half the +/-2 % band
    overshoot_margin_pt: 1.0
    fsw_spread_rel: 0.10    # "constant switching frequency": (max - min) / max <= this
    # the long-horizon expert (make long): the network should cost at most 1/this of the expert in C;
    # reported beside the computation verdict (the paper's claim itself is "less")
    computation_ratio_goal: 50.0
    long_sse_v: 0.1         # eq. (6) over the long expert's span "regulates": |steady-state error| <= this (V)
    # the grid search "tells sizes apart": the per-size mean validation accuracy ranges over more
    # than this many times the spread over seeds (median per-size sd); a flat curve fails it
    search_resolution_k: 2.0

export:
  cc: null                  # C compiler for the verification build (null = $CC, else cc)
  max_listed: 1000          # disagreements listed in verification.json (all are counted)
  closed_loop: [paper_normal, paper_load_disconnect, paper_load_double]  # C vs numpy ANN; [] = skip
  activation: tansig        # the C files' hidden activation: tansig (MATLAB's) or rational (no libm call)

hydra:
  callbacks:
    isolated_jobs:          # a multirun whose jobs would share data/ or reports/ is refused (use paths=sweep)
      _target_: boostnet.pipeline.callbacks.IsolatedJobs
    seed_inputs:            # paths.seed_from: link the upstream stage folders into paths.data_dir first
      _target_: boostnet.pipeline.callbacks.SeedInputs
  job:
    chdir: false
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
