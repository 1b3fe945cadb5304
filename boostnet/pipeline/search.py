"""search: hidden size x restarts grid for each model, validation accuracy, selection rule.

``search.epochs`` is the per-fit budget in the search for both models (BR: LM epochs, MLP: solver
iterations, i.e. max_iter); null = ``models.br.epochs`` / ``models.mlp.max_iter``. The final nets
(train stage) always get the full ``models.*`` budgets.

Writes ``search/results.parquet`` (one row per fit), ``search/selected.json`` (``{"hidden": int, ...}``;
deterministic) and ``search/timing.json`` (wall time; varies by run). In results.parquet every
column but ``fit_time_s`` is deterministic for a given config.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import boostnet
from boostnet import artifact_io
from boostnet.errors import within

from . import settings
from .config import experiment_config
from .lineage import StageRun
from .paths import data_dir


def search_settings(st: settings.Settings) -> dict:
    """What the search needs from the settings, with each model's hyperparameters at the search budget."""
    from boostnet.learning import search as grid  # torch: imported once the inputs are known to exist

    c = {"seed": st.seed, "features": list(st.features), **asdict(st.search)}
    with within("models"):
        c["params"] = {m: grid.model_params(asdict(st.models), m, c["epochs"]) for m in c["models"]}
    return c


def run(cfg) -> dict:
    st = settings.load(cfg)
    stage = StageRun(cfg, "search")
    # The inputs first: a missing or broken split is refused before torch is imported (seconds).
    frames = {
        p: stage.parquet(f"split/{p}.parquet", "split", artifact_io.SAMPLE_COLUMNS) for p in ("train", "val")
    }
    from boostnet.learning import search as grid

    c = search_settings(st)
    data = grid.load_split(frames, c["features"])
    tasks = [(m, h, c["seed"] + j) for m in c["models"] for h in c["hidden"] for j in range(c["seeds"])]
    t0 = time.perf_counter()
    rows = grid.run_fits(tasks, c["params"], data, n_jobs=c["n_jobs"], progress=c["progress"], desc="search")
    wall = time.perf_counter() - t0
    results = grid.results_frame(rows)
    sel = grid.select_hidden(results, c["select_by"], c["rule"])
    sel.update(
        {
            "stage": "search",
            "boostnet_version": boostnet.__version__,
            "config": experiment_config(cfg),
            "budget": {m: (p["epochs"] if m == "br" else p["max_iter"]) for m, p in c["params"].items()},
            "rows": {p: len(y) for p, (_, y) in data.items()},
        }
    )
    with stage:
        artifact_io.write_parquet(results, stage.out() / "results.parquet")
        artifact_io.write_json(sel, stage.out() / "selected.json")
        artifact_io.write_json(
            {
                "wall_time_s": wall,
                "fits": len(tasks),
                "n_jobs": c["n_jobs"],
                "fit_time_s_total": float(results["fit_time_s"].sum()),
            },
            stage.out() / "timing.json",
        )
        stage.commit()
    out = data_dir(cfg) / "search"
    print(
        f"search: {len(tasks)} fits in {wall:.1f} s; selected hidden={sel['hidden']} ({c['rule']} on "
        f"{c['select_by']}, best {sel['best_hidden']}, paper {grid.PAPER_HIDDEN}) -> {out}"
    )
    return sel
