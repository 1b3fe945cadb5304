"""Closed-loop selection: candidate networks beside the expert on the validation scenarios.

Every candidate (hidden size x restart) drives the converter on ``imitation.scenarios`` in the
evaluate stage's closed loop (the same plant, seed, divergence rule and metric options), all
candidates as rows of one batched simulation; their per-segment metrics are compared with the
expert's on the same scenarios by :func:`boostnet.imitation.compare` within ``imitation.margins``.
The scenarios are disjoint from every scenario the report scores, so the report's verdicts are made
on scenarios the network was not chosen on.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pandas as pd

from boostnet import imitation
from boostnet.controllers import make_expert
from boostnet.controllers.ann import NetworkBatch
from boostnet.metrics import batch_metrics
from boostnet.simulation import simulate

from . import settings
from .evaluate import load_scenarios, metric_options

SUMMARY_COLUMNS = ("candidate", "passed", "worst_use", "n_failed", "failures")


def validation_scenarios(st: settings.Settings) -> list:
    """The scenarios of ``imitation.scenarios``, drawn with the config's seed (as evaluate draws its own)."""
    return load_scenarios(st, st.imitation.scenarios)


def _metrics(ctrl, scenarios, copies: int, st: settings.Settings) -> pd.DataFrame:
    """Closed loop of ``ctrl`` on ``copies`` candidate-major copies of ``scenarios``; long-form
    metrics with a ``candidate`` column (the copy). One metric pass per scenario over every copy."""
    S = len(scenarios)
    res = simulate(
        scenarios * copies,
        ctrl,
        asdict(st.plant),
        seed=st.seed,
        on_diverge="record",
        diverge_v=float(st.evaluate.diverge_v),
    )
    opts = metric_options(st)
    frames = []
    for j, sc in enumerate(scenarios):
        cols = np.arange(copies) * S + j
        n = res.samples(int(cols[0]))
        m = batch_metrics(
            res.t_s[:n],
            res.vc_v[:n, cols],
            res.il_a[:n, cols],
            res.s[:n, cols],
            res.vref_v[:n, cols],
            sc.event_times(),
            pwm=ctrl.pwm,
            **opts,
        )
        frames.append(m.rename(columns={"run": "candidate"}).assign(scenario=sc.name))
    df = pd.concat(frames, ignore_index=True)
    return df[["candidate", "scenario", "segment", "metric", "value"]]


def expert_metrics(st: settings.Settings, scenarios) -> pd.DataFrame:
    """The expert's metrics on the validation scenarios (``candidate`` column dropped)."""
    return _metrics(make_expert(asdict(st.expert)), scenarios, 1, st).drop(columns="candidate")


def judge(
    networks: list[dict], features: list[str], st: settings.Settings, scenarios, expert: pd.DataFrame
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(checks, summary) of every network against the expert: :func:`boostnet.imitation.compare`'s
    rows and :func:`boostnet.imitation.summary`'s, ``candidate`` the index into ``networks``."""
    if not networks:
        return pd.DataFrame(), pd.DataFrame(columns=list(SUMMARY_COLUMNS))
    ctrl = NetworkBatch(networks, features, len(scenarios))
    cand = _metrics(ctrl, scenarios, len(networks), st)
    checks = imitation.compare(cand, expert, margins(st))
    return checks, imitation.summary(checks)


def margins(st: settings.Settings) -> imitation.Margins:
    return imitation.Margins.of(asdict(st.imitation.margins))


def pick(summary: pd.DataFrame) -> tuple[int, bool]:
    """(candidate, passed): the passing candidate with the smallest worst use (the first on ties);
    when none passes, the one with the smallest worst use."""
    if summary.empty:
        raise ValueError("no candidates")
    ok = summary[summary["passed"]]
    pool = ok if not ok.empty else summary
    k = int(pool.sort_values(["worst_use", "candidate"], kind="stable")["candidate"].iloc[0])
    return k, not ok.empty
