paths:
  data_dir: data
  reports_dir: reports
  seed_from: null
plant:
  name: paper
  vin_v: 70.0
  l_h: 0.01
  rl_ohm: 0.08
  c_f: 0.1
  fs_hz: 20000.0
expert:
  name: mpc
  horizon: 1
  cost: current_reference
  k_a_per_v: 10.0
  i_bias_a: 6.5
  i_max_a: 40.0
  load_feedforward: false
controllers:
  pi_paper:
    kp: 0.054
    ki: 8.86
    d_max: 0.95
  pi_tuned:
    kp_v: 31.25
    ki_v: 2631.0
    kp_i: 1.0
    ki_i: 390.8
    i_max_a: 40.0
    d_max: 0.95
  fixed_duty:
    duty: 0.3
dagger:
  rounds: 3
  episodes: 16
  eval_episodes: 32
  eval_overrides:
    duration_s: 0.6
    vref_levels: 1
    load_levels: 2
  hidden: 10
  epochs: 400
  restarts: 1
  replicates: 3
  n_jobs: 2
  ablation:
  - - vref_v
    - vc_v
    - il_a
  - - vref_v
    - vc_v
    - il_a
    - vin_v
  - - vref_v
    - vc_v
    - il_a
    - io_a
  - - vref_v
    - vc_v
    - il_a
    - vin_v
    - io_a
  - - vref_v
    - vc_v
    - il_a
    - iff_a
  heldout:
  - heldout_vref85
  - heldout_vref100
  - heldout_vref110
  - heldout_vref115
  - heldout_vref_steps
  - cpl_step
  - pulsed_load
  baseline_network: data/train/br
  progress: true
seed: 0
simulate:
  scenario: train
  duration_s: null
  episodes: 1
  stride: 1
  progress: true
split:
  train: 0.6
  val: 0.2
  test: 0.2
  stratify: false
  method: random
features:
- vref_v
- vc_v
- il_a
models:
  br:
    epochs: 1000
    mu: 0.005
    mu_dec: 0.1
    mu_inc: 10.0
    mu_max: 10000000000.0
    min_grad: 1.0e-07
    remove_constant: true
    min_grad_on: data
  mlp:
    solver: lbfgs
    max_iter: 2000
    alpha: 0.0001
    tol: 1.0e-06
search:
  models:
  - br
  - mlp
  hidden:
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  - 10
  - 11
  - 12
  - 13
  - 14
  - 15
  - 16
  - 17
  - 18
  - 19
  - 20
  - 21
  - 22
  - 23
  - 24
  - 25
  - 26
  - 27
  - 28
  - 29
  - 30
  seeds: 3
  epochs: 300
  select_by: br
  rule: closed_loop
  per_model: true
  n_jobs: 2
  progress: true
train:
  models:
  - br
  - mlp
  hidden: null
  restarts: 5
  select: closed_loop
imitation:
  scenarios:
  - conf/scenario/select/startup_light.yaml
  - conf/scenario/select/startup_heavy.yaml
  - conf/scenario/select/open_reconnect.yaml
  margins:
    settling_rel: 0.05
    settling_abs_s: 0.001
    sse_v: 0.1
    overshoot_pt: 0.5
    peak_il_rel: 0.05
    peak_il_abs_a: 1.0
    i_max_a: 40.0
evaluate:
  controllers:
  - mpc
  - ann_br
  - ann_mlp
  - pi_paper
  - pi_tuned
  - fixed_duty
  scenarios:
  - paper_normal
  - paper_load_disconnect
  - paper_load_double
  - light_load_dcm
  - full_load
  - vin_sag
  - vref_step
  - noise
  - mismatch_plus20
  - mismatch_minus20
  - delay
  - cpl_step
  - zip_mixed
  - pulsed_load
  - pv_sag
  - cpl_startup
  band: 0.02
  steady_window_s: 0.01
  osc_window_s: 0.2
  diverge_v: 1000.0
  literal_check: true
  literal_horizons:
  - 1
  progress: true
report:
  clip_v_factor: 1.3
  clip_i_factor: 1.5
  zoom_pre_s: 0.02
  zoom_post_s: 0.1
  zoom_clip: 0.02
  dpi: 100
  max_html_bytes: 2000000
  decision_load_ohm: 20.0
  decision_grid: 240
  tolerances:
    accuracy_pt: 0.5
    class_share_pt: 1.0
    split_pt: 0.5
    settle_ms: 10.0
    transient_pct: 1.0
    offset_pct: 0.5
    fragile_share: 0.1
    current_rel: 0.05
    efficiency_min: 0.5
    overshoot_margin_pt: 1.0
    fsw_spread_rel: 0.1
    computation_ratio_goal: 50.0
    long_sse_v: 0.1
    search_resolution_k: 2.0
export:
  cc: null
  max_listed: 1000
  closed_loop:
  - paper_normal
  - paper_load_disconnect
  - paper_load_double
  activation: tansig
dataset:
  name: paper
scale:
  name: full
