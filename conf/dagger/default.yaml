# DAgger vs behaviour cloning (stages/dagger.py, boostnet.learning.dagger); needs dataset=general data.
rounds: 3                 # DAgger iterations after round 0 (round 0 = BR on the split's train part)
episodes: 16              # fresh randomised episodes per round (dataset.* generator, own seed stream)
eval_episodes: 32         # fixed validation episodes for the closed-loop scores (own seed stream)
eval_overrides: {duration_s: 0.6, vref_levels: 1, load_levels: 2}   # ... one Vref, one load step each
hidden: 10                # fixed for every round and method (null = search/selected.json; see the report)
epochs: 400               # BR epochs per fit ("modest": models.br.epochs is 1000; other BR settings: models.br)
restarts: 1               # fits per round and method, best validation accuracy kept
replicates: 3             # independent repeats (seed, seed+1, ...) of the whole DAgger-vs-BC comparison
n_jobs: 2                 # the two methods' fits of a round run in parallel
ablation:                 # feature sets for the ablation (behaviour cloning on the base data)
  - [vref_v, vc_v, il_a]
  - [vref_v, vc_v, il_a, vin_v]
  - [vref_v, vc_v, il_a, io_a]
  - [vref_v, vc_v, il_a, vin_v, io_a]
  - [vref_v, vc_v, il_a, iff_a]   # iff_a = v io / Vin, the expert's load feed-forward current
heldout: [heldout_vref85, heldout_vref100, heldout_vref110, heldout_vref115, heldout_vref_steps,
          cpl_step, pulsed_load]   # the last two: a CPL step and a pulsed load (DC-microgrid loads)
baseline_network: data/train/br   # the 95 V-only network of the default pipeline (project-relative); null = skip
progress: true
