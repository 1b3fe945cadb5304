"""Thin Hydra entry points, one per pipeline stage: compose config -> call library -> write artifacts."""
