"""plots: CSV plot data for ``dvc plots`` from the pipeline's artifacts -> ``<paths.reports_dir>/plots/``."""

from __future__ import annotations

from boostnet.pipeline.lineage import verified_inputs
from boostnet.pipeline.paths import data_dir, reports_dir

from . import sweep


def run(cfg) -> dict:
    # The evaluation is what the plots are of (a missing one is an error, not an empty success);
    # the search and training curves are added where they exist.
    verified_inputs(cfg, "evaluate", ["evaluate/metrics.parquet", "evaluate/traces.parquet"])
    out = reports_dir(cfg) / "plots"
    written = sweep.plot_data(data_dir(cfg), out)
    print(f"plots: {len(written)} plot data files -> {out}")
    return {"written": [str(p) for p in written]}
