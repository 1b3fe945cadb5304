"""The report: reproduction table, errata, figures and tables from the pipeline's artifacts.

Knows nothing of Hydra. ``boostnet.report.stage`` (the report stage's body) loads the artifacts
(``artifacts.load_artifacts``), calls ``build.build_report`` and ``output.write_report``. Output
under the reports folder: ``report.md``, ``report.html`` (self-contained), ``figures/*.png`` and
``metrics.json`` (flat key -> number). ``sweep``, ``collect`` and ``plots`` report on sweeps and
write plot data. This package's ``__init__`` imports nothing, so each of these loads only what it
uses.
"""
