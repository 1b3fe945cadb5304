"""DAgger (Ross, Gordon & Bagnell 2011) for the BR network, against behaviour cloning at equal labels.

Round 0 (shared by both methods): a BR network fitted on the expert's own rollouts (the ``split``
stage's training part of the general dataset). Then for r = 1..R:

* **dagger**: draw ``episodes`` fresh randomised episodes (the general dataset's generator, seeded
  per round), roll the *current network* out on all of them in closed loop (one batched call)
  with the labelling expert as the shadow controller, keep every ``stride``-th visited state with
  the expert's decision as its label, add them to the aggregate, and refit the network from
  scratch (same hidden size, epochs and seed every round). Mixing parameter beta = 0: round 0
  already is pure expert data, so every later round rolls the network alone out.
* **bc** (behaviour cloning, the control): the same episodes, but the *expert* acts; its labels are
  subsampled (seeded) to exactly the number DAgger collected that round, so both methods have the
  same number of labels after every round.

After every round both networks are scored: accuracy on the base validation and test parts (the
expert's distribution), and in closed loop on a fixed set of validation episodes (drawn once from
their own seed stream, never trained on): ``mpc_agreement`` (share of steps where the network's
decision equals the labelling expert's at the same state), steady-state errors per episode segment
and IAE, with the expert's own closed-loop numbers on the same episodes as the reference.

``new_label_accuracy`` (round r >= 1): accuracy of the network the round started from on the labels the
round adds (DAgger: the states that network visited itself; BC: the expert's states).

Held-out scenarios are not used here (no selection by them); see :func:`heldout_metrics`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import dataset, network
from ..controllers.ann import ANNController
from ..controllers.base import Controller
from ..simulation import simulate
from . import search

METHODS = ("dagger", "bc")
#: Seed streams (SeedSequence entropy [seed, stream, ...]); the simulate stage's general dataset
#: uses default_rng(seed) itself, so none of these can coincide with it.
STREAM_ROUND, STREAM_EVAL, STREAM_SUBSAMPLE = 101, 102, 103
ROUND_COLUMNS = (
    "round",
    "method",
    "labels",
    "new_labels",
    "val_accuracy",
    "test_accuracy",
    "train_accuracy",
    "new_label_accuracy",
    "mpc_agreement",
    "cl_ss_err_mean_pct",
    "cl_ss_err_p95_pct",
    "cl_ss_err_max_pct",
    "cl_within_0p5_share",
    "cl_match_share",
    "cl_ss_gap_mean_pct",
    "cl_ss_gap_max_pct",
    "cl_iae_vs",
    "cl_iae_ratio",
    "cl_diverged",
    "gamma",
    "epochs",
    "fit_time_s",
)
#: What a fit reports besides its arrays (:func:`fit_br`).
FIT_KEYS = ("val_accuracy", "gamma", "epochs", "seed", "fit_time_s", "stop_reason", "n_params")


def rng_for(seed: int, stream: int, *extra: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(stream), *map(int, extra)]))


# ---------------------------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------------------------
def fit_br(X, y, hidden: int, params: dict, seed: int, Xval=None, yval=None, restarts: int = 1) -> dict:
    """Best of ``restarts`` BR fits (seed, seed+1, ...) by validation accuracy (on X, y without a
    validation set); one thread each (:func:`boostnet.learning.search.fit_restarts`)."""
    data = {"train": (X, y), "val": (X, y) if Xval is None else (Xval, yval)}
    row = search.fit_restarts("br", hidden, seed, params, data, restarts, keep=True)
    return {"arrays": row["_arrays"], **{k: row[k] for k in FIT_KEYS}}


# ---------------------------------------------------------------------------------------------
# Closed loop
# ---------------------------------------------------------------------------------------------
def segment_table(res, band: float = 0.02, steady_window_s: float = 0.01) -> pd.DataFrame:
    """Per scenario and segment: |steady-state error| in % of Vref, IAE, settling time, diverged."""
    rows = []
    for b, sc in enumerate(res.scenarios):
        m = res.metrics(b, band=band, steady_window_s=steady_window_s, agree_until_diverged=True)
        segs = {}
        for g, metric, value in zip(m["segment"], m["metric"], m["value"]):
            segs.setdefault(int(g), {})[metric] = float(value)
        bounds = [0.0] + [t for t in sc.event_times()]
        for g, d in sorted(segs.items()):
            vref = sc.vref_v.at(bounds[g]) if g < len(bounds) else sc.vref_v.value[-1]
            rows.append(
                {
                    "scenario": sc.name,
                    "episode": b,
                    "segment": g,
                    "vref_v": vref,
                    "ss_err_pct": 100.0 * abs(d["steady_state_error_v"]) / vref,
                    "ss_err_v": d["steady_state_error_v"],
                    "iae_vs": d["iae_vs"],
                    "settling_time_s": d["settling_time_s"],
                    "overshoot_pct": d["overshoot_pct"],
                    "diverged": d["diverged"],
                    "mpc_agreement": d.get("mpc_agreement", math.nan),
                    "duty_mean": d["duty_mean"],
                }
            )
    return pd.DataFrame(rows)


def closed_loop_summary(
    seg: pd.DataFrame, res=None, ref: pd.DataFrame | None = None, tol_pct: float = 0.5
) -> dict:
    """Aggregates of a segment table (NaN errors, i.e. diverged segments, count as failures).

    With ``ref`` (the expert's segment table on the same episodes): ``cl_match_share`` is the share
    of the segments the expert ends within ``tol_pct`` of Vref that the network ends within it too,
    ``cl_ss_gap_*_pct`` the mean and largest |error_net - error_expert| per segment (% of Vref).
    """
    err = seg["ss_err_pct"].to_numpy(dtype=float)
    fin = np.where(np.isfinite(err), err, np.inf)
    out = {
        "cl_ss_err_mean_pct": float(np.mean(err[np.isfinite(err)])) if np.isfinite(err).any() else math.nan,
        "cl_ss_err_p95_pct": float(np.percentile(fin, 95)) if len(fin) else math.nan,
        "cl_ss_err_max_pct": float(np.max(fin)) if len(fin) else math.nan,
        "cl_within_0p5_share": float(np.mean(fin <= tol_pct)) if len(fin) else math.nan,
        "cl_iae_vs": float(np.nansum(seg["iae_vs"])),
        "cl_diverged": int((seg.groupby("episode")["diverged"].max() > 0).sum()),
    }
    if ref is not None:
        j = seg.merge(ref, on=["episode", "segment"], suffixes=("", "_ref"))
        ok_ref = j["ss_err_pct_ref"].to_numpy(dtype=float) <= tol_pct
        e_net = np.where(np.isfinite(j["ss_err_v"]), j["ss_err_v"], np.inf)
        gap = (
            np.abs(e_net - j["ss_err_v_ref"].to_numpy(dtype=float))
            / j["vref_v"].to_numpy(dtype=float)
            * 100.0
        )
        net_ok = np.where(np.isfinite(j["ss_err_pct"]), j["ss_err_pct"], np.inf) <= tol_pct
        out["cl_match_share"] = float(np.mean(net_ok[ok_ref])) if ok_ref.any() else math.nan
        out["cl_ss_gap_mean_pct"] = float(np.mean(gap)) if len(gap) else math.nan
        out["cl_ss_gap_max_pct"] = float(np.max(gap)) if len(gap) else math.nan
    if res is not None and res.agree is not None:
        ok = np.isfinite(res.vc_v)
        out["mpc_agreement"] = float(np.mean(res.agree[ok]))
    return out


def rollout(
    arrays: dict,
    features: list[str],
    scenarios,
    model: dict,
    shadow: Controller,
    *,
    name: str = "ann",
    seed: int = 0,
):
    """The network acting on every scenario (one batched call), ``shadow`` labelling each state."""
    ctl = ANNController(arrays, features, name=name)
    return simulate(scenarios, ctl, model, shadow=shadow, seed=seed, on_diverge="record", diverge_v=1000.0)


# ---------------------------------------------------------------------------------------------
# The experiment
# ---------------------------------------------------------------------------------------------
@dataclass
class DaggerResult:
    rounds: pd.DataFrame
    networks: dict = field(default_factory=dict)  # (method, round) -> arrays
    fits: dict = field(default_factory=dict)  # (method, round) -> fit info (no arrays)
    labels: dict = field(default_factory=dict)  # method -> DataFrame of the labels added after round 0
    expert_reference: dict = field(default_factory=dict)
    eval_segments: pd.DataFrame | None = None  # per round/method/episode/segment
    timing: dict = field(default_factory=dict)


def eval_episode_spec(spec: dict, episodes: int, overrides: dict | None = None) -> dict:
    """The validation episodes' spec: ``spec`` with ``overrides`` (``dagger.eval_overrides``: one
    reference and one load step each, long enough for the expert to settle, so that "ends within
    0.5 %" means something; reference steps are covered by the held-out scenarios)."""
    out = dict(spec, **(overrides or {}))
    out["episodes"] = int(episodes)
    return dataset.check_spec(out)


def _xy(df: pd.DataFrame, features: list[str]):
    return df[list(features)].to_numpy(dtype=np.float64), df["s_opt"].to_numpy(dtype=np.int64)


def run_dagger(
    base: dict,
    *,
    mpc: Controller,
    model: dict,
    spec: dict,
    features: list[str],
    hidden: int,
    br_params: dict,
    seed: int,
    rounds: int,
    episodes: int,
    eval_episodes: int,
    eval_overrides: dict | None = None,
    restarts: int = 1,
    n_jobs: int = 1,
    band: float = 0.02,
    steady_window_s: float = 0.01,
    log=print,
    eval_seed: int | None = None,
) -> DaggerResult:
    """DAgger and equal-label behaviour cloning from the same round-0 network (module docstring).

    base: {"train", "val", "test"} DataFrames of expert samples (the split stage's parts).
    spec: the general dataset's settings (``dataset.*``); each round draws ``episodes`` episodes.
    eval_seed: the validation episodes' seed (default ``seed``; replicates share one set).
    """
    spec = dataset.check_spec(spec)
    label_model = spec["label_model"]
    stride = spec["stride"]
    round_spec = dict(spec, episodes=int(episodes))
    eval_spec = eval_episode_spec(spec, eval_episodes, eval_overrides)
    Xva, yva = _xy(base["val"], features)
    Xte, yte = _xy(base["test"], features)
    Xtr0, ytr0 = _xy(base["train"], features)
    timing = {"fit_s": 0.0, "rollout_s": 0.0, "eval_s": 0.0}

    eval_rng = rng_for(seed if eval_seed is None else eval_seed, STREAM_EVAL)
    eval_scs = dataset.draw_episodes(eval_spec, model, eval_rng, prefix="eval")
    eval_shadow = dataset.labelling_expert(mpc, eval_scs, model, label_model)
    t0 = time.perf_counter()
    ref_res = simulate(eval_scs, eval_shadow, model, seed=seed)
    ref_seg = segment_table(ref_res, band, steady_window_s)
    expert_ref = closed_loop_summary(ref_seg)
    timing["eval_s"] += time.perf_counter() - t0

    def score(method, r, fit, n_labels, n_new, new_label_acc):
        arrays = fit["arrays"]
        t1 = time.perf_counter()
        res = rollout(
            arrays,
            features,
            eval_scs,
            model,
            dataset.labelling_expert(mpc, eval_scs, model, label_model),
            name=method,
            seed=seed,
        )
        seg = segment_table(res, band, steady_window_s)
        timing["eval_s"] += time.perf_counter() - t1
        cl = closed_loop_summary(seg, res, ref_seg)
        row = {
            "round": r,
            "method": method,
            "labels": n_labels,
            "new_labels": n_new,
            "val_accuracy": network.accuracy(arrays, Xva, yva),
            "test_accuracy": network.accuracy(arrays, Xte, yte),
            "train_accuracy": math.nan,
            "new_label_accuracy": new_label_acc,
            **cl,
            "cl_iae_ratio": cl["cl_iae_vs"] / expert_ref["cl_iae_vs"]
            if expert_ref["cl_iae_vs"] > 0
            else math.nan,
            "gamma": fit["gamma"],
            "epochs": fit["epochs"],
            "fit_time_s": fit["fit_time_s"],
        }
        return row, seg.assign(round=r, method=method)

    result = DaggerResult(rounds=pd.DataFrame(), expert_reference=expert_ref, timing=timing)
    rows, segs = [], [ref_seg.assign(round=-1, method="expert")]

    t0 = time.perf_counter()
    fit0 = fit_br(Xtr0, ytr0, hidden, br_params, seed, Xva, yva, restarts)
    timing["fit_s"] += time.perf_counter() - t0
    agg = {m: base["train"][list(features) + ["s_opt"]].copy() for m in METHODS}
    new = {m: [] for m in METHODS}
    current = {}
    for m in METHODS:
        fit = dict(fit0)
        result.networks[(m, 0)] = fit["arrays"]
        result.fits[(m, 0)] = {k: v for k, v in fit.items() if k != "arrays"}
        row, seg = score(m, 0, fit, len(agg[m]), 0, math.nan)
        row["train_accuracy"] = network.accuracy(fit["arrays"], Xtr0, ytr0)
        rows.append(row)
        segs.append(seg)
        current[m] = fit
    log(
        f"dagger: round 0: {len(agg['dagger'])} labels, agreement {rows[0]['mpc_agreement']:.4f}, "
        f"within 0.5 %: {rows[0]['cl_within_0p5_share']:.3f} (expert {expert_ref['cl_within_0p5_share']:.3f})"
    )

    for r in range(1, int(rounds) + 1):
        scs = dataset.draw_episodes(round_spec, model, rng_for(seed, STREAM_ROUND, r), prefix=f"round{r}")
        labeller = dataset.labelling_expert(mpc, scs, model, label_model)
        t1 = time.perf_counter()
        res = rollout(current["dagger"]["arrays"], features, scs, model, labeller, name="dagger", seed=seed)
        d_new = dataset.samples_frame(res, stride, labels="shadow", episode_offset=r * 10_000)
        # what the network did at the states it visited, against the expert's label there
        Xn, yn = _xy(d_new, features)
        prior_acc = {"dagger": network.accuracy(current["dagger"]["arrays"], Xn, yn)}
        b_all, _ = dataset.expert_rollouts(
            scs, mpc, model, stride=stride, label_model=label_model, seed=seed, episode_offset=r * 10_000
        )
        timing["rollout_s"] += time.perf_counter() - t1
        pick = rng_for(seed, STREAM_SUBSAMPLE, r).choice(
            len(b_all), size=min(len(d_new), len(b_all)), replace=False
        )
        b_new = b_all.iloc[np.sort(pick)].reset_index(drop=True)
        Xb, yb = _xy(b_new, features)
        prior_acc["bc"] = network.accuracy(current["bc"]["arrays"], Xb, yb)
        for m, df in (("dagger", d_new), ("bc", b_new)):
            new[m].append(df.assign(round=r))
            agg[m] = pd.concat([agg[m], df[list(features) + ["s_opt"]]], ignore_index=True)
        t1 = time.perf_counter()
        tasks = [(*_xy(agg[m], features), hidden, br_params, seed, Xva, yva, restarts) for m in METHODS]
        fits = dict(zip(METHODS, search.fan_out(fit_br, tasks, n_jobs)))
        timing["fit_s"] += time.perf_counter() - t1
        for m in METHODS:
            fit = fits[m]
            result.networks[(m, r)] = fit["arrays"]
            result.fits[(m, r)] = {k: v for k, v in fit.items() if k != "arrays"}
            row, seg = score(m, r, fit, len(agg[m]), len(d_new), prior_acc[m])
            row["train_accuracy"] = network.accuracy(fit["arrays"], *_xy(agg[m], features))
            rows.append(row)
            segs.append(seg)
            current[m] = fit
        last = {x["method"]: x for x in rows[-2:]}
        log(
            f"dagger: round {r}: +{len(d_new)} labels each ({len(agg['dagger'])} total); agreement "
            f"dagger {last['dagger']['mpc_agreement']:.4f} / bc {last['bc']['mpc_agreement']:.4f}; within 0.5 %: "
            f"{last['dagger']['cl_within_0p5_share']:.3f} / {last['bc']['cl_within_0p5_share']:.3f}"
        )

    df = pd.DataFrame(rows)
    result.rounds = df[list(ROUND_COLUMNS)].astype(
        {
            "round": "int64",
            "labels": "int64",
            "new_labels": "int64",
            "cl_diverged": "int64",
            "epochs": "int64",
        }
    )
    result.labels = {m: (pd.concat(v, ignore_index=True) if v else pd.DataFrame()) for m, v in new.items()}
    result.eval_segments = pd.concat(segs, ignore_index=True)
    return result


# ---------------------------------------------------------------------------------------------
# Feature ablation and held-out scenarios
# ---------------------------------------------------------------------------------------------
def ablation(
    base: dict,
    feature_sets: list[list[str]],
    *,
    mpc,
    model,
    spec,
    hidden,
    br_params,
    seed,
    eval_episodes,
    eval_overrides=None,
    restarts=1,
    n_jobs=1,
    band=0.02,
    steady_window_s=0.01,
):
    """Behaviour cloning on the base data with each feature set: accuracy and closed loop.

    Returns (table, {label: (arrays, features)}); the closed loop runs on the validation episodes of
    :func:`run_dagger` (same seed stream), so the rows are comparable with its round 0.
    """
    spec = dataset.check_spec(spec)
    eval_spec = eval_episode_spec(spec, eval_episodes, eval_overrides)
    eval_scs = dataset.draw_episodes(eval_spec, model, rng_for(seed, STREAM_EVAL), prefix="eval")
    tasks = []
    for feats in feature_sets:
        Xtr, ytr = _xy(base["train"], feats)
        Xva, yva = _xy(base["val"], feats)
        tasks.append((Xtr, ytr, hidden, br_params, seed, Xva, yva, restarts))
    fits = search.fan_out(fit_br, tasks, n_jobs)
    rows, nets, ref = [], {}, None
    for feats, fit in zip(feature_sets, fits):
        label = "+".join(feats)
        expert = dataset.labelling_expert(mpc, eval_scs, model, spec["label_model"])
        res = rollout(fit["arrays"], feats, eval_scs, model, expert, name=label, seed=seed)
        if not rows:  # the expert's own closed loop on the same episodes, once
            ref_expert = dataset.labelling_expert(mpc, eval_scs, model, spec["label_model"])
            ref = segment_table(simulate(eval_scs, ref_expert, model, seed=seed), band, steady_window_s)
        cl = closed_loop_summary(segment_table(res, band, steady_window_s), res, ref)
        rows.append(
            {
                "features": label,
                "n_inputs": len(feats),
                "val_accuracy": fit["val_accuracy"],
                "test_accuracy": network.accuracy(fit["arrays"], *_xy(base["test"], feats)),
                **cl,
                "gamma": fit["gamma"],
                "fit_time_s": fit["fit_time_s"],
            }
        )
        nets[label] = (fit["arrays"], list(feats))
    return pd.DataFrame(rows), nets


def heldout_metrics(
    controllers: dict,
    scenarios,
    mpc: Controller,
    model: dict,
    *,
    seed: int = 0,
    band: float = 0.02,
    steady_window_s: float = 0.01,
    trace_every: int = 10,
):
    """Every controller on every held-out scenario (batched per controller), like the evaluate stage.

    controllers: {name: Controller or (arrays, features)}; networks get ``mpc`` as the shadow
    (``mpc_agreement``). Returns (metrics long frame: controller, scenario, segment, metric, value;
    traces every ``trace_every``-th sample: controller, scenario, t_s, vref_v, vc_v, il_a, s, load_ohm).
    """
    mets, traces = [], []
    for name, c in controllers.items():
        if isinstance(c, Controller):
            res = simulate(scenarios, c, model, seed=seed, on_diverge="record", diverge_v=1000.0)
        else:
            res = rollout(c[0], c[1], scenarios, model, mpc, name=name, seed=seed)
        mets.append(
            res.metrics(band=band, steady_window_s=steady_window_s, controller=name, segment_vref=True)
        )
        traces.append(res.traces(every=trace_every, controller=name))
    metrics = pd.concat(mets, ignore_index=True)
    return metrics.astype({"segment": "int64"}), pd.concat(traces, ignore_index=True)


def heldout_verdicts(
    metrics: pd.DataFrame, reference: str = "mpc", tol_pct: float = 0.5, settle_rel: float = 0.10
) -> list[dict]:
    """Per controller and scenario: does every segment end within ``tol_pct`` of Vref, and does every
    segment settle (2 % band) within ``settle_rel`` of the reference controller's settling time?

    A segment the reference never leaves the band in (settling 0) needs settling 0 too; a segment
    that never settles (NaN) fails. Returns rows with the worst numbers and the failing segments.
    """
    wide = (
        metrics.set_index(["controller", "scenario", "segment", "metric"])["value"]
        .unstack("metric")
        .reset_index()
    )
    ref = wide[wide["controller"] == reference].set_index(["scenario", "segment"])
    out = []
    for (ctl, scn), g in wide.groupby(["controller", "scenario"], sort=False):
        ss_pct, ts_rel, fail_ss, fail_ts = [], [], [], []
        for r in g.itertuples(index=False):
            seg = int(r.segment)
            e = (
                abs(r.steady_state_error_v) / r.vref_v * 100.0
                if np.isfinite(r.steady_state_error_v)
                else np.inf
            )
            ss_pct.append(e)
            if not e <= tol_pct:
                fail_ss.append(seg)
            ts_ref = ref.loc[(scn, seg), "settling_time_s"] if (scn, seg) in ref.index else np.nan
            ts = r.settling_time_s
            if not np.isfinite(ts):
                fail_ts.append(seg)
                ts_rel.append(np.inf)
            elif np.isfinite(ts_ref) and ts_ref > 0:
                rel = (ts - ts_ref) / ts_ref
                ts_rel.append(rel)
                if abs(rel) > settle_rel:
                    fail_ts.append(seg)
            elif np.isfinite(ts_ref):  # reference stays inside the band
                ts_rel.append(0.0 if ts == 0 else np.inf)
                if ts != 0:
                    fail_ts.append(seg)
            else:
                ts_rel.append(np.nan)
        diverged = float(np.nansum(g["diverged"])) > 0 if "diverged" in g else False
        out.append(
            {
                "controller": ctl,
                "scenario": scn,
                "segments": len(g),
                "max_ss_err_pct": float(np.max(ss_pct)),
                "ss_ok": not fail_ss and not diverged,
                "ss_fail_segments": fail_ss,
                "max_settling_rel": float(np.nanmax(np.abs(ts_rel)))
                if np.isfinite(ts_rel).any() or np.isinf(ts_rel).any()
                else None,
                "settle_ok": not fail_ts and not diverged,
                "settle_fail_segments": fail_ts,
                "settling_time_s": [float(x) for x in g["settling_time_s"]],
                "mpc_agreement": (
                    float(np.nanmean(g["mpc_agreement"]))
                    if "mpc_agreement" in g and np.isfinite(g["mpc_agreement"]).any()
                    else None
                ),
                "diverged": diverged,
            }
        )
    return out


__all__ = [
    "METHODS",
    "DaggerResult",
    "ablation",
    "closed_loop_summary",
    "fit_br",
    "heldout_metrics",
    "heldout_verdicts",
    "rollout",
    "run_dagger",
    "segment_table",
]
