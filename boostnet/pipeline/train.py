"""train: the final nets at the selected hidden size, best of ``train.restarts`` by validation accuracy.

Writes ``train/<model>/`` for each of ``train.models``: ``weights.npz`` + ``model.json`` (the common
network format, boostnet.network), ``metrics.json`` (test/val/train accuracy, test confusion
matrix [[tn, fp], [fn, tp]], ...), and ``train/br/history.parquet`` (trainbr's per-epoch record).
Everything but ``fit_time_s`` in metrics.json is deterministic for a given config.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import pandas as pd

import boostnet
from boostnet import artifact_io, network
from boostnet.errors import MissingArtifactError, within
from boostnet.learning import search as grid

from . import settings
from .config import experiment_config
from .lineage import lineage, verified_inputs
from .paths import data_dir


def train_settings(st: settings.Settings) -> dict:
    """What the final fits need: the full ``models.*`` budgets; workers and progress from ``search``."""
    c = {
        "seed": st.seed,
        "features": list(st.features),
        **asdict(st.train),
        "n_jobs": st.search.n_jobs,
        "progress": st.search.progress,
    }
    with within("models"):
        c["params"] = {m: grid.model_params(asdict(st.models), m) for m in c["models"]}
    return c


def selected_hidden(cfg) -> tuple[int, str]:
    path = data_dir(cfg) / "search" / "selected.json"
    sel = artifact_io.read_json(path, "search")
    h = sel.get("hidden")
    if isinstance(h, bool) or not isinstance(h, int) or h < 1:
        raise MissingArtifactError(path, "search", f"invalid ('hidden' = {h!r})")
    return int(h), "search/selected.json"  # relative: artifacts do not record where they live


def run(cfg) -> dict:
    c = train_settings(settings.load(cfg))
    inputs = verified_inputs(cfg, "split", [f"split/{p}.parquet" for p in ("train", "val", "test")])
    if c["hidden"] is not None:
        hidden, source = c["hidden"], "train.hidden"
    else:
        inputs += verified_inputs(cfg, "search", ["search/selected.json"])
        hidden, source = selected_hidden(cfg)
    data = grid.load_split(data_dir(cfg) / "split", c["features"], ("train", "val", "test"))
    tasks = [(m, hidden, c["seed"] + j) for m in c["models"] for j in range(c["restarts"])]
    t0 = time.perf_counter()
    rows = grid.run_fits(
        tasks, c["params"], data, n_jobs=c["n_jobs"], progress=c["progress"], keep=True, desc="train"
    )
    wall = time.perf_counter() - t0
    Xte, yte = data["test"]
    out = data_dir(cfg) / "train"
    summary = {}
    outputs = []
    for m in c["models"]:
        mine = [r for r in rows if r["model"] == m]
        best = grid.best_fit(mine)
        arrays = best["_arrays"]
        metrics = {
            "model": m,
            "hidden": hidden,
            "hidden_source": source,
            "seed": best["seed"],
            "test_accuracy": network.accuracy(arrays, Xte, yte),
            "val_accuracy": best["val_accuracy"],
            "train_accuracy": best["train_accuracy"],
            "confusion_matrix": network.confusion_matrix(arrays, Xte, yte),
            "confusion_matrix_layout": "[[tn, fp], [fn, tp]] on the test split, 1 = switch ON",
            "fit_time_s": best["fit_time_s"],
            "n_params": best["n_params"],
            "epochs": best["epochs"],
            "stop_reason": best["stop_reason"],
            "rows": {p: len(y) for p, (_, y) in data.items()},
            "restarts": [
                {k: r[k] for k in ("seed", "val_accuracy", "train_accuracy", "epochs", "stop_reason")}
                for r in mine
            ],
        }
        if m == "br":
            metrics.update(gamma=best["gamma"], log_evidence=best["log_evidence"])
        meta = {
            "model": m,
            "features": c["features"],
            "seed": best["seed"],
            "stage": "train",
            "boostnet_version": boostnet.__version__,
            "estimator_metadata": best["_meta"],
            "config": experiment_config(cfg),
        }
        outputs.append((m, arrays, meta, metrics, best["_history"]))
        summary[m] = metrics
    for m, arrays, meta, metrics, history in outputs:  # write only after every fit succeeded
        d = out / m
        network.save_network(d, arrays, meta)
        artifact_io.write_json(metrics, d / "metrics.json")
        if history is not None:
            artifact_io.write_parquet(pd.DataFrame(history), d / "history.parquet")
    artifact_io.write_json(
        {"wall_time_s": wall, "fits": len(tasks), "n_jobs": c["n_jobs"]}, out / "timing.json"
    )
    # metrics.json carries measured fit times, so the networks themselves are what is hashed.
    vouched = [out / m / f for m in c["models"] for f in ("weights.npz", "model.json")]
    vouched += [out / m / "history.parquet" for m in c["models"] if (out / m / "history.parquet").is_file()]
    artifact_io.write_json(
        {"stage": "train", **lineage(cfg, inputs=inputs, outputs=vouched)}, out / "meta.json"
    )
    print(
        f"train: hidden={hidden} ({source}) in {wall:.1f} s; "
        + ", ".join(f"{m} test {s['test_accuracy']:.4f}" for m, s in summary.items())
        + f" -> {out}"
    )
    return summary
