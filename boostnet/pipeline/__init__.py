"""The pipeline layer: stage graph, settings, lineage, registries and the stages' bodies.

Nothing here is imported by the core (plant, scenario, controllers, simulation, metrics) or by
``boostnet.learning``; ``boostnet.report`` and ``boostnet.export`` build on it, and ``stages/`` is
only the Hydra entry of each stage (``boostnet.pipeline.runner.main``). Importing this package
imports nothing heavy: every stage body is imported when its stage runs.
"""
