"""train: the final nets at the selected hidden size, best of ``train.restarts`` by validation accuracy.

Writes ``train/<model>/`` for each of ``train.models``: ``weights.npz`` + ``model.json`` (the common
network format, boostnet.learning.network), ``metrics.json`` (test/val/train accuracy, test confusion
matrix [[tn, fp], [fn, tp]], ...), and ``train/br/history.parquet`` (trainbr's per-epoch record).
Everything but ``fit_time_s`` in metrics.json is deterministic for a given config.
"""

from __future__ import annotations

import time

import hydra
import pandas as pd
from omegaconf import DictConfig

import boostnet
from boostnet import artifact_io
from boostnet.errors import MissingArtifactError
from boostnet.learning import network
from boostnet.learning import search as S

from ._common import check_seed, data_dir, experiment_config, lineage, one_line_errors, to_dict, verified_inputs
from .search import features_list


def check_config(cfg: DictConfig) -> dict:
    tc = to_dict(cfg.train)
    c = {
        "seed": check_seed(cfg),
        "features": S.check_features(features_list(cfg)),
        "models": S.check_models("train.models", tc.get("models")),
        "hidden": S.check_int("train.hidden", tc.get("hidden"), 1, allow_none=True),
        "restarts": S.check_int("train.restarts", tc.get("restarts"), 1),
        # No train.n_jobs key: the fits share the search's worker count.
        "n_jobs": S.check_n_jobs("search.n_jobs", cfg.search.n_jobs),
        "progress": S.check_bool("search.progress", cfg.search.progress),
    }
    models_cfg = to_dict(cfg.models)
    c["params"] = {m: S.model_params(models_cfg, m) for m in c["models"]}
    return c


def selected_hidden(cfg: DictConfig) -> tuple[int, str]:
    path = data_dir(cfg) / "search" / "selected.json"
    sel = artifact_io.read_json(path, "search")
    h = sel.get("hidden")
    if not S.is_int(h) or h < 1:
        raise MissingArtifactError(path, "search", f"invalid ('hidden' = {h!r})")
    return int(h), "search/selected.json"  # relative: artifacts do not record where they live


def run(cfg: DictConfig) -> dict:
    c = check_config(cfg)
    inputs = verified_inputs(cfg, "split", [f"split/{p}.parquet" for p in ("train", "val", "test")])
    if c["hidden"] is not None:
        hidden, source = c["hidden"], "train.hidden"
    else:
        inputs += verified_inputs(cfg, "search", ["search/selected.json"])
        hidden, source = selected_hidden(cfg)
    data = S.load_split(data_dir(cfg) / "split", c["features"], ("train", "val", "test"))
    tasks = [(m, hidden, c["seed"] + j) for m in c["models"] for j in range(c["restarts"])]
    t0 = time.perf_counter()
    rows = S.run_fits(tasks, c["params"], data, n_jobs=c["n_jobs"], progress=c["progress"], keep=True,
                      desc="train")
    wall = time.perf_counter() - t0
    Xte, yte = data["test"]
    out = data_dir(cfg) / "train"
    summary = {}
    outputs = []
    for m in c["models"]:
        mine = [r for r in rows if r["model"] == m]
        best = max(mine, key=lambda r: r["val_accuracy"])  # first maximum = lowest seed
        arrays = best["_arrays"]
        metrics = {
            "model": m, "hidden": hidden, "hidden_source": source, "seed": best["seed"],
            "test_accuracy": network.accuracy(arrays, Xte, yte),
            "val_accuracy": best["val_accuracy"], "train_accuracy": best["train_accuracy"],
            "confusion_matrix": network.confusion_matrix(arrays, Xte, yte),
            "confusion_matrix_layout": "[[tn, fp], [fn, tp]] on the test split, 1 = switch ON",
            "fit_time_s": best["fit_time_s"], "n_params": best["n_params"], "epochs": best["epochs"],
            "stop_reason": best["stop_reason"],
            "rows": {p: len(y) for p, (_, y) in data.items()},
            "restarts": [{k: r[k] for k in ("seed", "val_accuracy", "train_accuracy", "epochs", "stop_reason")}
                         for r in mine],
        }
        if m == "br":
            metrics.update(gamma=best["gamma"], log_evidence=best["log_evidence"])
        meta = {"model": m, "features": c["features"], "seed": best["seed"], "stage": "train",
                "boostnet_version": boostnet.__version__, "estimator_metadata": best["_meta"],
                "config": experiment_config(cfg)}
        outputs.append((m, arrays, meta, metrics, best["_history"]))
        summary[m] = metrics
    for m, arrays, meta, metrics, history in outputs:  # write only after every fit succeeded
        d = out / m
        network.save_network(d, arrays, meta)
        artifact_io.write_json(metrics, d / "metrics.json")
        if history is not None:
            artifact_io.write_parquet(pd.DataFrame(history), d / "history.parquet")
    artifact_io.write_json({"wall_time_s": wall, "fits": len(tasks), "n_jobs": c["n_jobs"]}, out / "timing.json")
    # metrics.json carries measured fit times, so the networks themselves are what is hashed.
    vouched = [out / m / f for m in c["models"] for f in ("weights.npz", "model.json")]
    vouched += [out / m / "history.parquet" for m in c["models"] if (out / m / "history.parquet").is_file()]
    artifact_io.write_json({"stage": "train", **lineage(cfg, inputs=inputs, outputs=vouched)}, out / "meta.json")
    print(f"train: hidden={hidden} ({source}) in {wall:.1f} s; " + ", ".join(
        f"{m} test {s['test_accuracy']:.4f}" for m, s in summary.items()) + f" -> {out}")
    return summary


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
