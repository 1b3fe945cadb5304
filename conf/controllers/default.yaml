pi_paper: {kp: 0.054, ki: 8.86, d_max: 0.95}
fixed_duty: {duty: 0.3}
