"""plots: CSV plot data for ``dvc plots`` from the pipeline's artifacts -> ``<paths.reports_dir>/plots/``."""

from __future__ import annotations

from boostnet.pipeline.lineage import Inputs, stage_config
from boostnet.pipeline.paths import data_dir, reports_dir

from . import sweep


def run(cfg) -> dict:
    # The evaluation is what the plots are of (a missing one is an error, not an empty success);
    # the search and training curves are added where they exist.
    inputs = Inputs(data_dir(cfg), "plots", stage_config(cfg, "plots"))
    inputs.meta("evaluate")
    out = reports_dir(cfg) / "plots"
    written = sweep.plot_data(data_dir(cfg), out, inputs=inputs)
    print(f"plots: {len(written)} plot data files -> {out}")
    return {"written": [str(p) for p in written]}
