"""train: the final nets at the selected hidden size: ``train.restarts`` fits (seeds seed, seed+1, ...),
the one kept chosen by ``train.select`` (val_accuracy, evidence, or first: MATLAB's one initialisation).

Writes ``train/<model>/`` for each of ``train.models``: ``weights.npz`` + ``model.json`` (the common
network format, boostnet.network), ``metrics.json`` (test/val/train accuracy, test confusion
matrix [[tn, fp], [fn, tp]], every restart, the fit on the split's other method), every restart's
network in ``restarts/<seed>/``, and ``train/br/history.parquet`` (trainbr's per-epoch record).
Everything but ``fit_time_s`` in metrics.json is deterministic for a given config.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import pandas as pd

import boostnet
from boostnet import artifact_io, network
from boostnet.errors import MissingArtifactError, within

from . import settings
from .config import experiment_config
from .lineage import StageRun
from .paths import data_dir

RESTART_KEYS = (
    "seed",
    "cl_passed",
    "cl_worst_use",
    "val_accuracy",
    "train_accuracy",
    "test_accuracy",
    "epochs",
    "stop_reason",
    "gamma",
    "n_params",
    "log_evidence",
)


def train_settings(st: settings.Settings) -> dict:
    """What the final fits need: the full ``models.*`` budgets; workers and progress from ``search``."""
    from boostnet.learning import search as grid  # torch: imported once the inputs are known to exist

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


def closed_loop_scores(st, rows: list[dict], features: list[str]) -> None:
    """Each fit's closed loop on the validation scenarios against the expert (boostnet.pipeline.selection):
    ``cl_passed``, ``cl_worst_use`` and ``cl_failures`` added to its row."""
    from . import selection

    scen = selection.validation_scenarios(st)
    expert = selection.expert_metrics(st, scen)
    _, summ = selection.judge([r["_arrays"] for r in rows], features, st, scen, expert)
    for r, s in zip(rows, summ.itertuples()):
        r["cl_passed"], r["cl_worst_use"], r["cl_failures"] = bool(s.passed), float(s.worst_use), s.failures


def selected_hidden(inputs) -> tuple[int, str]:
    """The search's selected hidden size, read through lineage (``inputs``: a lineage.Inputs)."""
    rel = "search/selected.json"
    h = inputs.json(rel, "search").get("hidden")
    if isinstance(h, bool) or not isinstance(h, int) or h < 1:
        raise MissingArtifactError(inputs.root / rel, "search", f"invalid ('hidden' = {h!r})")
    return int(h), rel  # relative: artifacts do not record where they live


def selected_hidden_by_model(inputs, models) -> dict[str, tuple[int, str]]:
    """Each model's size from the search (``hidden_by_model``, search.per_model); a selected.json
    without it (an older search) gives every model its ``hidden``."""
    h, rel = selected_hidden(inputs)
    own = inputs.json(rel, "search").get("hidden_by_model") or {}
    out = {}
    for m in models:
        v = own.get(m, h)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise MissingArtifactError(
                inputs.root / rel, "search", f"invalid ('hidden_by_model.{m}' = {v!r})"
            )
        out[m] = (int(v), rel if m not in own else f"{rel} (hidden_by_model.{m})")
    return out


def run(cfg) -> dict:
    st = settings.load(cfg)
    stage = StageRun(cfg, "train")
    # The inputs first: a missing split or search is refused before torch is imported (seconds).
    frames = {
        p: stage.parquet(f"split/{p}.parquet", "split", artifact_io.SAMPLE_COLUMNS)
        for p in ("train", "val", "test")
    }
    if st.train.hidden is not None:
        sizes = {m: (st.train.hidden, "train.hidden") for m in st.train.models}
    else:
        sizes = selected_hidden_by_model(stage, st.train.models)
    from boostnet.learning import search as grid

    c = train_settings(st)
    data = grid.load_split(frames, c["features"])
    # The split's other method (random <-> blocked), where the split stage wrote it: one more fit
    # per model on it, so the report can set the two test accuracies side by side.
    alt_method = stage.meta("split").get("alt", {}).get("method")
    alt = None
    if alt_method and all(stage.has(f"split/alt/{p}.parquet", "split") for p in ("train", "val", "test")):
        alt = grid.load_split(
            {
                p: stage.parquet(f"split/alt/{p}.parquet", "split", artifact_io.SAMPLE_COLUMNS)
                for p in ("train", "val", "test")
            },
            c["features"],
        )
    tasks = [(m, sizes[m][0], c["seed"] + j) for m in c["models"] for j in range(c["restarts"])]
    t0 = time.perf_counter()
    rows = grid.run_fits(
        tasks, c["params"], data, n_jobs=c["n_jobs"], progress=c["progress"], keep=True, desc="train"
    )
    alt_rows = []
    if alt is not None:
        alt_tasks = [(m, sizes[m][0], c["seed"]) for m in c["models"]]
        alt_rows = grid.run_fits(
            alt_tasks, c["params"], alt, n_jobs=c["n_jobs"], progress=False, keep=True, desc="alt"
        )
    wall = time.perf_counter() - t0
    Xte, yte = data["test"]
    cl_wall = 0.0
    if c["select"] == "closed_loop":
        t1 = time.perf_counter()
        closed_loop_scores(st, rows, c["features"])
        cl_wall = time.perf_counter() - t1
    summary = {}
    outputs = []
    for m in c["models"]:
        mine = [r for r in rows if r["model"] == m]
        for r in mine:
            r["test_accuracy"] = network.accuracy(r["_arrays"], Xte, yte)
        if c["select"] == "closed_loop":
            from . import selection

            k, _ = selection.pick(
                pd.DataFrame(
                    {
                        "candidate": range(len(mine)),
                        "passed": [r["cl_passed"] for r in mine],
                        "worst_use": [r["cl_worst_use"] for r in mine],
                    }
                )
            )
            best = mine[k]
        else:
            with within("train"):
                best = grid.select_fit(mine, c["select"])
        arrays = best["_arrays"]
        metrics = {
            "model": m,
            "hidden": sizes[m][0],
            "hidden_source": sizes[m][1],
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
            "selected_by": c["select"],
            "restarts": [{k: r[k] for k in RESTART_KEYS if k in r} for r in mine],
        }
        if c["select"] == "closed_loop":
            metrics["closed_loop"] = {
                "passed": best["cl_passed"],
                "worst_use": best["cl_worst_use"],
                "failures": best["cl_failures"],
                "scenarios": list(st.imitation.scenarios),
            }
        for r in alt_rows:
            if r["model"] == m:
                Xa, ya = alt["test"]
                metrics["alt_split"] = {
                    "method": alt_method,
                    "seed": r["seed"],
                    "test_accuracy": network.accuracy(r["_arrays"], Xa, ya),
                    "val_accuracy": r["val_accuracy"],
                    "epochs": r["epochs"],
                    "stop_reason": r["stop_reason"],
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
        restarts = [
            (r["seed"], r["_arrays"], dict(meta, seed=r["seed"], estimator_metadata=r["_meta"])) for r in mine
        ]
        outputs.append((m, arrays, meta, metrics, best["_history"], restarts))
        summary[m] = metrics
    with stage:  # written only after every fit succeeded; committed together
        for m, arrays, meta, metrics, history, restarts in outputs:
            d = stage.out(m)
            network.save_network(d, arrays, meta)
            for seed, a, rmeta in restarts:  # every restart's network: evaluate runs each in closed loop
                network.save_network(d / "restarts" / str(seed), a, rmeta)
            artifact_io.write_json(metrics, d / "metrics.json")
            if history is not None:
                artifact_io.write_parquet(pd.DataFrame(history), d / "history.parquet")
        artifact_io.write_json(
            {"wall_time_s": wall, "closed_loop_s": cl_wall, "fits": len(tasks), "n_jobs": c["n_jobs"]},
            stage.out() / "timing.json",
        )
        stage.commit()
    out = data_dir(cfg) / "train"
    print(
        f"train: hidden {', '.join(f'{m} {h}' for m, (h, _) in sizes.items())} in {wall:.1f} s; "
        + ", ".join(f"{m} test {s['test_accuracy']:.4f}" for m, s in summary.items())
        + f" -> {out}"
    )
    return summary
