"""plots: CSV plot data for ``dvc plots`` from the pipeline's artifacts -> ``<paths.reports_dir>/plots/``."""

from __future__ import annotations

from boostnet.pipeline.paths import data_dir, reports_dir

from . import sweep


def run(cfg) -> dict:
    out = reports_dir(cfg) / "plots"
    written = sweep.plot_data(data_dir(cfg), out)
    print(f"plots: {len(written)} plot data files -> {out}")
    return {"written": [str(p) for p in written]}
