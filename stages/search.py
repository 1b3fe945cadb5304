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

import hydra
from omegaconf import DictConfig, ListConfig

import boostnet
from boostnet import artifact_io
from boostnet.errors import ConfigError
from boostnet.learning import search as S

from ._common import check_seed, data_dir, experiment_config, lineage, one_line_errors, to_dict, verified_inputs


def features_list(cfg: DictConfig):
    f = cfg.features
    return list(f) if isinstance(f, ListConfig) else f


def check_config(cfg: DictConfig) -> dict:
    """Everything the search needs, validated before any file is read or written."""
    sc = to_dict(cfg.search)
    c = {
        "seed": check_seed(cfg),
        "features": S.check_features(features_list(cfg)),
        "models": S.check_models("search.models", sc.get("models")),
        "hidden": S.check_hidden_list("search.hidden", sc.get("hidden")),
        "seeds": S.check_int("search.seeds", sc.get("seeds"), 1),
        "epochs": S.check_int("search.epochs", sc.get("epochs"), 1, allow_none=True),
        "n_jobs": S.check_n_jobs("search.n_jobs", sc.get("n_jobs")),
        "progress": S.check_bool("search.progress", sc.get("progress")),
        "rule": sc.get("rule"),
        "select_by": sc.get("select_by"),
    }
    if c["rule"] not in S.RULES:
        raise ConfigError("search.rule", c["rule"], f"one of {list(S.RULES)}")
    if c["select_by"] not in c["models"]:
        raise ConfigError("search.select_by", c["select_by"], f"one of search.models {c['models']}")
    models_cfg = to_dict(cfg.models)
    c["params"] = {m: S.model_params(models_cfg, m, c["epochs"]) for m in c["models"]}
    return c


def run(cfg: DictConfig) -> dict:
    c = check_config(cfg)
    inputs = verified_inputs(cfg, "split", ["split/train.parquet", "split/val.parquet"])
    data = S.load_split(data_dir(cfg) / "split", c["features"], ("train", "val"))
    tasks = [(m, h, c["seed"] + j) for m in c["models"] for h in c["hidden"] for j in range(c["seeds"])]
    t0 = time.perf_counter()
    rows = S.run_fits(tasks, c["params"], data, n_jobs=c["n_jobs"], progress=c["progress"], desc="search")
    wall = time.perf_counter() - t0
    results = S.results_frame(rows)
    sel = S.select_hidden(results, c["select_by"], c["rule"])
    sel.update({
        "stage": "search", "boostnet_version": boostnet.__version__, "config": experiment_config(cfg),
        "budget": {m: (p["epochs"] if m == "br" else p["max_iter"]) for m, p in c["params"].items()},
        "rows": {p: len(y) for p, (_, y) in data.items()},
    })
    out = data_dir(cfg) / "search"
    artifact_io.write_parquet(results, out / "results.parquet")
    artifact_io.write_json(sel, out / "selected.json")
    # results.parquet carries measured fit times, so only selected.json is vouched for by hash.
    artifact_io.write_json({"stage": "search", **lineage(cfg, inputs=inputs, outputs=[out / "selected.json"])},
                  out / "meta.json")
    artifact_io.write_json({"wall_time_s": wall, "fits": len(tasks), "n_jobs": c["n_jobs"],
                   "fit_time_s_total": float(results["fit_time_s"].sum())}, out / "timing.json")
    print(f"search: {len(tasks)} fits in {wall:.1f} s; selected hidden={sel['hidden']} ({c['rule']} on "
          f"{c['select_by']}, best {sel['best_hidden']}, paper {S.PAPER_HIDDEN}) -> {out}")
    return sel


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
