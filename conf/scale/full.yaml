# @package _global_
# The paper's sizes.
scale:
  name: full
