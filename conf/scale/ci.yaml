# @package _global_
# Small and fast, for CI and smoke tests.
scale:
  name: ci
simulate:
  duration_s: 0.3
