# @package _global_
# The paper's training data (default): the expert MPC on the one `simulate.scenario` episode (95 V).
dataset:
  name: paper
