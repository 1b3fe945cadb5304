"""Grid search over the hidden size (x restarts) for the BR and MLP nets, and the selection rule.

Every fit runs on one thread (torch and BLAS), in-process or in a joblib worker, so results do not
depend on ``n_jobs``; only ``fit_time_s`` differs between runs.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pandas as pd
import torch
from joblib import Parallel, delayed
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from boostnet import network
from boostnet.dataset import load_features
from boostnet.errors import ConfigError
from boostnet.learning.mlp import MLPNetwork
from boostnet.learning.trainbr import BRNetwork

#: The estimator of each model name, in report order (boostnet.pipeline.registry.MODELS has the same names).
ESTIMATORS = {"br": BRNetwork, "mlp": MLPNetwork}
MODELS = tuple(ESTIMATORS)
RULES = ("one_se", "best")
PAPER_HIDDEN = 15
RESULT_COLUMNS = (
    "model",
    "hidden",
    "seed",
    "val_accuracy",
    "train_accuracy",
    "fit_time_s",
    "gamma",
    "n_params",
    "epochs",
    "stop_reason",
    "log_evidence",
)


def model_params(models_cfg: dict, model: str, epochs: int | None = None) -> dict:
    """Estimator hyperparameters (all but hidden/random_state) from ``models.<model>``, validated.

    ``epochs`` overrides the iteration budget: BR ``epochs``, MLP ``max_iter``.
    """
    p = dict(models_cfg.get(model) or {})
    if epochs is not None:
        p["epochs" if model == "br" else "max_iter"] = int(epochs)
    cls = ESTIMATORS[model]
    allowed = set(cls().get_params()) - {"hidden", "random_state"}
    unknown = sorted(set(p) - allowed)
    if unknown:
        raise ConfigError(f"{model}.{unknown[0]}", p[unknown[0]], f"one of the keys {sorted(allowed)}")
    try:
        cls(hidden=1, random_state=0, **p)._validate_params()
    except ConfigError as exc:  # the estimators name their own parameter; say where it came from
        raise exc.within(model) from None
    return p


def make_estimator(model: str, hidden: int, seed: int, params: dict):
    return ESTIMATORS[model](hidden=int(hidden), random_state=int(seed), **params)


# ---------------------------------------------------------------------------------------------
# Data
# ---------------------------------------------------------------------------------------------
def load_split(frames: dict, features: list[str]) -> dict:
    """{part: (X float64 (n, d), y int64 (n,))} from the split stage's tables ({part: DataFrame})."""
    out = {}
    for part, df in frames.items():
        if {"io_a", "iff_a"} & set(features) - set(df.columns) and {"vc_v", "load_ohm", "vin_v"} <= set(
            df.columns
        ):
            # the paper dataset's samples carry the load, not the load features: derive them
            df = df.assign(**dict(zip(("io_a", "iff_a"), load_features(df))))
        missing = [f for f in features if f not in df.columns]
        if missing:
            raise ConfigError("features", features, f"columns of {part}.parquet: {list(df.columns)}")
        if not all(pd.api.types.is_numeric_dtype(df[f]) for f in features):
            raise ConfigError("features", features, "numeric columns")
        out[part] = (df[list(features)].to_numpy(dtype=np.float64), df["s_opt"].to_numpy(dtype=np.int64))
    return out


# ---------------------------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------------------------
@contextlib.contextmanager
def single_thread():
    """One thread for torch and BLAS: deterministic sums, and no oversubscription in workers."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with threadpool_limits(limits=1):
            yield
    finally:
        torch.set_num_threads(n)


def fit_one(model: str, hidden: int, seed: int, params: dict, data: dict, keep: bool = False) -> dict:
    """Fit one net on data['train'], score its exported arrays on train/val; a results row.

    ``keep``: also return the common-format arrays, the estimator metadata and (BR) the history.
    """
    (Xtr, ytr), (Xva, yva) = data["train"], data["val"]
    with single_thread():
        est = make_estimator(model, hidden, seed, params).fit(Xtr, ytr)
    arrays = network.br_to_network(est) if model == "br" else est.to_arrays()
    meta = est.metadata()
    row = {
        "model": model,
        "hidden": int(hidden),
        "seed": int(seed),
        "val_accuracy": network.accuracy(arrays, Xva, yva),
        "train_accuracy": network.accuracy(arrays, Xtr, ytr),
        "fit_time_s": float(est.fit_time_s_),
        "gamma": float(est.gamma_) if model == "br" else math.nan,
        "n_params": int(est.n_params_),
        "epochs": int(est.n_epochs_ if model == "br" else est.n_iter_),
        "stop_reason": est.stop_reason_ if model == "br" else meta["stop_reason"],
        "log_evidence": float(est.log_evidence_) if model == "br" else math.nan,
    }
    if keep:
        meta.pop("fit_time_s", None)  # timing lives in metrics.json; model.json stays deterministic
        row["_arrays"], row["_meta"] = arrays, meta
        row["_history"] = dict(est.history_) if model == "br" else None
    return row


def _cost(model: str, hidden: int) -> float:
    """Relative fit cost (measured: BR epoch ~0.7 ms x h, MLP iteration ~0.25 ms x h + 0.7 ms)."""
    return hidden * (3.0 if model == "br" else 1.0) + 1.0


def best_fit(rows: list[dict]) -> dict:
    """The row with the highest ``val_accuracy``; the first such row on ties (lowest seed of restarts)."""
    best = None
    for row in rows:
        if best is None or row["val_accuracy"] > best["val_accuracy"]:
            best = row
    return best


SELECT_RULES = ("val_accuracy", "evidence", "first")


def select_fit(rows: list[dict], rule: str = "val_accuracy") -> dict:
    """The restart kept by ``rule``: ``val_accuracy`` (highest; lowest seed on ties), ``evidence``
    (highest log evidence, MacKay's criterion; models without one fall back to val_accuracy) or
    ``first`` (the first seed's single initialisation, as MATLAB trains one)."""
    if rule not in SELECT_RULES:
        raise ConfigError("select", rule, f"one of {list(SELECT_RULES)}")
    if rule == "first":
        return rows[0]
    if rule == "evidence" and all(math.isfinite(r.get("log_evidence", math.nan)) for r in rows):
        best = None
        for row in rows:
            if best is None or row["log_evidence"] > best["log_evidence"]:
                best = row
        return best
    return best_fit(rows)


def fit_restarts(
    model: str, hidden: int, seed: int, params: dict, data: dict, restarts: int = 1, keep: bool = False
) -> dict:
    """Best of ``restarts`` fits (seeds seed, seed+1, ...; :func:`fit_one` rows) by validation accuracy."""
    return best_fit([fit_one(model, hidden, seed + j, params, data, keep) for j in range(int(restarts))])


def fan_out(
    fn,
    calls: list[tuple],
    n_jobs: int = 1,
    *,
    cost: list[float] | None = None,
    progress: bool = False,
    desc: str = "fits",
) -> list:
    """``fn(*args)`` for every ``args`` of ``calls``; the results come back in call order.

    Calls start in decreasing ``cost`` (longest first; ties and ``cost=None`` in call order), in this
    process when ``n_jobs == 1`` or there is one call, else in ``n_jobs`` joblib workers (-1: all
    cores). ``fn`` must not depend on where it runs (the fits here use one thread each).
    """
    order = list(range(len(calls)))
    if cost is not None:
        order.sort(key=lambda i: -cost[i])
    out: list = [None] * len(calls)
    # The bar advances by each call's share of the total cost, so that its rate and ETA stay true
    # while the longest fits run first (counting calls, 1/180 after a minute read as a 3-hour run).
    total = float(sum(cost)) if cost is not None else float(len(calls))
    share = [float(c) for c in cost] if cost is not None else [1.0] * len(calls)
    fmt = "{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}{postfix}]"
    with tqdm(total=total, desc=desc, disable=not progress, leave=False, bar_format=fmt) as bar:
        if n_jobs == 1 or len(calls) == 1:
            results = (fn(*calls[i]) for i in order)
        else:
            workers = min(n_jobs, len(calls)) if n_jobs > 0 else n_jobs
            # Processes, also inside a joblib worker (a Hydra joblib job), where joblib would
            # otherwise fall back to threads: fits share no global state then (warnings, BLAS).
            results = Parallel(n_jobs=workers, backend="loky", return_as="generator")(
                delayed(fn)(*calls[i]) for i in order
            )
        for k, (i, result) in enumerate(zip(order, results), 1):
            out[i] = result
            bar.set_postfix_str(f"{k}/{len(calls)} fits", refresh=False)
            bar.update(share[i])
    return out


def run_fits(
    tasks: list[tuple[str, int, int]],
    params: dict[str, dict],
    data: dict,
    n_jobs: int = 1,
    progress: bool = False,
    keep: bool = False,
    desc: str = "fits",
) -> list[dict]:
    """Fit every (model, hidden, seed) task (:func:`fit_one`); rows come back in task order."""
    return fan_out(
        fit_one,
        [(*t, params[t[0]], data, keep) for t in tasks],
        n_jobs,
        cost=[_cost(t[0], t[1]) for t in tasks],
        progress=progress,
        desc=desc,
    )


def results_frame(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame([{k: r[k] for k in RESULT_COLUMNS} for r in rows], columns=list(RESULT_COLUMNS))
    df = df.astype(
        {
            "model": "string",
            "hidden": "int64",
            "seed": "int64",
            "n_params": "int64",
            "epochs": "int64",
            "stop_reason": "string",
        }
    )
    rank = {m: j for j, m in enumerate(MODELS)}
    df = df.sort_values(["model", "hidden", "seed"], key=lambda s: s.map(rank) if s.name == "model" else s)
    return df.reset_index(drop=True)


# ---------------------------------------------------------------------------------------------
# Selection
# ---------------------------------------------------------------------------------------------
def size_stats(results: pd.DataFrame, model: str) -> pd.DataFrame:
    """Per hidden size: mean, std (ddof 1), n and standard error of the validation accuracy."""
    r = results[results["model"] == model]
    g = r.groupby("hidden")["val_accuracy"]
    st = pd.DataFrame({"mean": g.mean(), "std": g.std(ddof=1), "n": g.size()}).sort_index()
    st["std"] = st["std"].fillna(0.0)
    st["se"] = st["std"] / np.sqrt(st["n"])
    return st


def select_hidden(results: pd.DataFrame, select_by: str, rule: str) -> dict:
    """``best``: the size with the highest mean val accuracy (ties: the smaller);
    ``one_se``: the smallest size whose mean is within one standard error of that best mean."""
    if rule not in RULES:
        raise ConfigError("rule", rule, f"one of {list(RULES)}")
    st = size_stats(results, select_by)
    if st.empty:
        raise ConfigError("select_by", select_by, "a model present in the search results")
    best = int(st["mean"].idxmax())  # first maximum = smallest size
    threshold = float(st.loc[best, "mean"] - st.loc[best, "se"])
    hidden = best if rule == "best" else int(st.index[st["mean"] >= threshold][0])
    per_size = {}
    for m in results["model"].drop_duplicates():
        s = size_stats(results, m)
        per_size[str(m)] = {
            str(h): {"mean": float(r["mean"]), "std": float(r["std"]), "se": float(r["se"]), "n": int(r["n"])}
            for h, r in s.iterrows()
        }
    return {
        "hidden": hidden,
        "rule": rule,
        "select_by": select_by,
        "best_hidden": best,
        "best_mean_val_accuracy": float(st.loc[best, "mean"]),
        "threshold": threshold,
        "paper_hidden": PAPER_HIDDEN,
        "mean_val_accuracy": {m: {h: v["mean"] for h, v in d.items()} for m, d in per_size.items()},
        "per_size": per_size,
    }
