pi_paper: {kp: 0.054, ki: 8.86, d_max: 0.95}
pi_tuned: {kp_v: 31.25, ki_v: 2631.0, kp_i: 1.0, ki_i: 390.8, i_max_a: 40.0, d_max: 0.95}   # produced by: python -m boostnet.pipeline.tune (seed 0)
fixed_duty: {duty: 0.3}
