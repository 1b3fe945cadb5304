"""Thin Hydra entry points, one per pipeline stage: each calls boostnet.pipeline.runner.main."""
