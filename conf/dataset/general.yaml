# @package _global_
# Generalising training data (issue 9): many seeded episodes drawn at once and simulated in ONE
# batched call (boostnet.dataset). Use with its own folders, e.g. `make general`:
#   paths.data_dir=data/general paths.reports_dir=reports/general
dataset:
  name: general
  episodes: 64              # training episodes (one batched simulate call)
  duration_s: 0.25          # per episode (simulate.duration_s, if set, overrides it)
  stride: 4                 # keep every 4th sample of each episode (20 kHz samples are near-duplicates)
  vref_v: [80.0, 120.0]     # reference, uniform; vref_levels equal-length steps per episode
  vref_levels: 2
  vin_v: [60.0, 80.0]       # input voltage, uniform, constant per episode
  min_boost_v: 5.0          # every reference at least this far above the episode's Vin
  load_w: [0.0, 1500.0]     # load power, uniform; load_levels equal-length steps, R = Vref^2 / P
  load_levels: 3
  lc_spread: 0.2            # true L and C uniform within +-20 % of the plant preset, per episode
  startup_share: 0.25       # share of episodes starting at (Vin, 0 A); others from a random state
  i0_max_a: 20.0            # ... with i uniform in [0, i0_max_a] and v uniform in [Vin, 1.02 Vref]
  label_model: true_plant   # the expert labels with each episode's true L, C (nominal: the preset)
  cpl_share: 0.2            # share of episodes whose load powers are constant power (a CPL), not resistors
  pulsed_share: 0.2         # ... and with 5 ms constant-power pulses every 50 ms on top of the resistors
# The expert of the paper's data (K = 10 A/V, constant b = 6.5 A) only suits 95 V / 20 ohm. Across
# the range: load feed-forward b = v^2 / (R Vin), and K = 3 A/V, the largest gain without a start-up
# overshoot at the smallest boost ratio (measured: K = 5 overshoots 4.7 %, K = 10 10 % at Vref 80 V /
# Vin 70-80 V; a boost converter cannot remove that charge at light load).
expert:
  k_a_per_v: 3.0
  load_feedforward: true
# Network inputs: the expert's law needs the load and Vin (feature ablation, dagger stage). Given
# (Vin, io) a small net has to build the product v io / Vin itself and leaves 0.8-2 % offsets at
# high load; iff_a (= v io / Vin, the expert's feed-forward current, measured from v, io and Vin)
# hands it over directly. The ablation (dagger stage) keeps the (Vin, io) variant for comparison.
features: [vref_v, vc_v, il_a, iff_a]
search:
  hidden: [2, 4, 6, 8, 10, 12, 15, 20]
  seeds: 2
general:
  controller_source: dagger # which network evaluate uses as ann_br: dagger (dagger/dagger/) or train (train/br/)
evaluate:
  scenarios: [heldout_vref85, heldout_vref100, heldout_vref110, heldout_vref115, heldout_vref_steps,
              paper_normal, paper_load_disconnect, paper_load_double, vref_step, full_load, light_load_dcm,
              vin_sag, mismatch_plus20, mismatch_minus20, cpl_step, zip_mixed, pulsed_load, pv_sag, cpl_startup]
