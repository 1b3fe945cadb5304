"""Performs like its expert, in closed loop (boostnet.imitation) and the closed-loop selection
(boostnet.pipeline.selection): each margin moved across its boundary on hand-made metrics, and a
runaway network with the higher accuracy losing to an exact one."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from boostnet import imitation, network
from boostnet.controllers.ann import ANNController, NetworkBatch
from boostnet.export.synthetic import law_network
from boostnet.imitation import Margins
from boostnet.pipeline import selection, settings
from boostnet.simulation import simulate

from .stagehelp import make_cfg

M = Margins()  # settling x1.05 + 1 ms, sse 0.1 V, overshoot +0.5 pt, current min(x1.05, 40 A) + 1 A


def frames(expert: dict, cand: dict, scenario="s", segment=0):
    e = pd.DataFrame(
        {"scenario": scenario, "segment": segment, "metric": list(expert), "value": list(expert.values())}
    )
    c = pd.DataFrame(
        {
            "candidate": 0,
            "scenario": scenario,
            "segment": segment,
            "metric": list(cand),
            "value": list(cand.values()),
        }
    )
    return c, e


def check(metric, x, y, margins=M):
    c, e = frames({metric: y}, {metric: x})
    return imitation.compare(c, e, margins).iloc[0]


@pytest.mark.parametrize(
    "metric,y,inside,outside",
    [
        ("settling_time_s", 0.080, 0.080 * 1.05 + 0.001 - 1e-6, 0.080 * 1.05 + 0.001 + 1e-6),
        ("settling_time_s", 0.0, 0.00099, 0.00101),  # a step the expert rides out: the 1 ms floor
        ("steady_state_error_v", -0.64, -0.54 - 1e-6, -0.54 + 1e-3),  # two-sided
        ("steady_state_error_v", -0.64, -0.74 + 1e-6, -0.74 - 1e-3),
        ("overshoot_pct", 0.3, 0.8 - 1e-6, 0.8 + 1e-6),
        ("undershoot_pct", 0.0, 0.5 - 1e-6, 0.5 + 1e-6),
        ("peak_il_a", 12.0, 12.6 + 1.0 - 1e-6, 12.6 + 1.0 + 1e-6),  # relative part: 12 x 1.05 + 1
        ("peak_il_a", 39.0, 41.0 - 1e-6, 41.0 + 1e-6),  # capped: max(40 A, expert) + 1 A
        ("peak_il_a", 40.23, 41.23 - 1e-6, 41.23 + 1e-6),  # the expert above the cap: its own + 1 A
    ],
)
def test_each_margin_moves_across_its_boundary(metric, y, inside, outside):
    a, b = check(metric, inside, y), check(metric, outside, y)
    assert a["ok"] and a["use"] <= 1.0
    assert not b["ok"] and b["use"] > 1.0


def test_one_sided_checks_do_not_punish_better_and_nan_rules():
    assert check("settling_time_s", 0.01, 0.08)["use"] == 0.0  # faster than the expert
    assert check("overshoot_pct", 0.0, 3.0)["use"] == 0.0
    assert check("peak_il_a", 10.0, 40.2)["use"] == 0.0
    assert check("settling_time_s", math.nan, 0.08)["use"] == math.inf  # never settles, the expert does
    assert check("settling_time_s", math.nan, math.nan)["ok"]  # neither settles: not applicable
    assert check("steady_state_error_v", math.nan, -0.6)["use"] == math.inf
    assert check("diverged", 1.0, 0.0)["use"] == math.inf
    assert check("diverged", 1.0, 1.0)["use"] == math.inf  # diverging is never "like" anything
    assert check("diverged", 0.0, 0.0)["ok"]


def test_margins_are_the_config_and_can_be_tightened():
    st = settings.load(make_cfg())
    m = selection.margins(st)
    assert m == Margins()  # conf/config.yaml's imitation.margins are the documented defaults
    tight = Margins(sse_v=0.01)
    assert check("steady_state_error_v", -0.60, -0.64)["ok"]
    assert not check("steady_state_error_v", -0.60, -0.64, tight)["ok"]
    assert "0.1 V" in m.describe() and "1.05" in m.describe()


def test_summary_worst_use_and_failures():
    c = pd.DataFrame(
        {
            "candidate": [0, 0, 1, 1],
            "scenario": "s",
            "segment": 0,
            "metric": ["overshoot_pct", "steady_state_error_v"] * 2,
            "value": [0.5, -0.6, 2.0, -0.6],
        }
    )
    e = pd.DataFrame(
        {
            "scenario": "s",
            "segment": 0,
            "metric": ["overshoot_pct", "steady_state_error_v"],
            "value": [0.3, -0.64],
        }
    )
    s = imitation.summary(imitation.compare(c, e, M))
    assert list(s["passed"]) == [True, False]
    assert s["worst_use"].iloc[0] == pytest.approx(0.4)
    assert s["worst_use"].iloc[1] == pytest.approx(1.7 / 0.5)
    assert "overshoot_pct on s seg 0 (2 vs 0.3)" in s["failures"].iloc[1]
    assert selection.pick(s) == (0, True)


def runaway_network():
    """A network that agrees with the law on most states, but switches ON whenever vc < 96 V: at the
    reference it holds the switch on and the current runs away."""
    a = law_network(4)
    b = {k: np.array(v, dtype=float) for k, v in a.items()}
    b["W1"] = np.zeros_like(a["W1"])
    b["b1"] = np.zeros_like(a["b1"])
    b["W1"][0, 1] = -50.0 / (a["x_max"][1] - a["x_min"][1]) * 2  # steep in vc (scaled input)
    xs96 = 2 * (96.0 - a["x_min"][1]) / (a["x_max"][1] - a["x_min"][1]) - 1
    b["b1"][0] = -b["W1"][0, 1] * xs96
    b["W2"] = np.zeros_like(a["W2"])
    b["W2"][0] = 1.0
    b["b2"] = np.array(0.0)
    b["y_gain"], b["y_offset"], b["threshold"] = np.array(1.0), np.array(0.0), np.array(0.0)
    return b


def test_selection_picks_the_exact_candidate_over_a_runaway_with_higher_accuracy():
    st = settings.load(make_cfg())
    exact, runaway = law_network(4), runaway_network()
    feats = ["vref_v", "vc_v", "il_a"]
    # Validation samples the runaway gets right more often: states near the strip where both agree
    # and a share where the exact law's steep units are off by construction.
    rng = np.random.default_rng(0)
    X = np.column_stack([np.full(400, 95.0), rng.uniform(60, 110, 400), rng.uniform(0, 40, 400)])
    y = network.decide(runaway, X)
    y[:20] = 1 - y[:20]
    acc_runaway, acc_exact = network.accuracy(runaway, X, y), network.accuracy(exact, X, y)
    assert acc_runaway > acc_exact  # the offline score prefers the runaway
    scen = selection.validation_scenarios(st)
    expert = selection.expert_metrics(st, scen)
    checks, summ = selection.judge([runaway, exact], feats, st, scen, expert)
    assert not summ["passed"].iloc[0] and summ["passed"].iloc[1]
    assert selection.pick(summ) == (1, True)
    bad = checks[(checks["candidate"] == 0) & ~checks["ok"]]
    assert {"peak_il_a", "settling_time_s"} <= set(bad["check"])  # the current runs away, v collapses
    assert summ["worst_use"].iloc[0] == math.inf


def test_network_batch_rows_equal_single_network_runs():
    """Candidates as rows of one batch decide exactly as each network alone (the selection's runs are
    the evaluate stage's closed loop)."""
    st = settings.load(make_cfg())
    scen = selection.validation_scenarios(st)[:2]
    nets = [law_network(4), law_network(6, seed=3, steepness=0.7)]
    feats = ["vref_v", "vc_v", "il_a"]
    from dataclasses import asdict

    both = simulate(scen * 2, NetworkBatch(nets, feats, len(scen)), asdict(st.plant), on_diverge="record")
    for k, a in enumerate(nets):
        one = simulate(scen, ANNController(a, feats), asdict(st.plant), on_diverge="record")
        assert np.array_equal(both.vc_v[:, k * 2 : (k + 1) * 2], one.vc_v, equal_nan=True)
        assert np.array_equal(both.s[:, k * 2 : (k + 1) * 2], one.s, equal_nan=True)


def test_first_move_costs_give_the_experts_own_decisions():
    """The cost gap's costs: each expert's decision is the argmin of its two first-move costs (ties
    OFF), so the gap of its own decision is 0 and that of the other is >= 0."""
    from boostnet.controllers import make_expert
    from boostnet.controllers.base import ControlContext
    from boostnet.plant import PlantParams

    rng = np.random.default_rng(4)
    n = 300
    v, i = rng.uniform(60, 110, n), rng.uniform(0, 45, n)
    g = np.where(rng.random(n) < 0.2, 0.0, 1.0 / rng.uniform(8, 40, n))
    ctx = ControlContext.at(PlantParams.broadcast(n, 2e-3, 0.1, 0.2), g, np.full(n, 70.0), 5e-5)
    st = settings.load(make_cfg())
    from dataclasses import asdict

    long = settings.load(make_cfg("variant=long"))
    for cfg in (asdict(st.expert), dict(asdict(st.expert), horizon=3), asdict(long.expert)):
        ex = make_expert(cfg)
        J = ex.first_move_costs(v, i, np.full(n, 95.0), ctx)
        d = ex.decide(v, i, np.full(n, 95.0), ctx).astype(int)
        best = np.where(J[:, 1] < J[:, 0], 1, 0)
        assert np.array_equal(d, best), cfg.get("name")
        assert np.all(J[np.arange(n), d] <= J[np.arange(n), 1 - d])


def test_knn_learnability_tells_a_function_of_the_inputs_from_one_of_a_hidden_variable():
    """boostnet.learning.feature_sets on hand-made episodes: a label that is a function of (v, i) has
    a small leave-one-episode-out error on (v, i); one that depends on the load too sits near the base
    rate on (v, i) and falls once io_a is given."""
    from boostnet.learning.feature_sets import knn_errors

    rng = np.random.default_rng(1)
    rows = []
    for e in range(6):
        n = 2000
        v, i = rng.uniform(90, 100, n), rng.uniform(0, 20, n)
        load = rng.choice([10.0, 40.0], n)
        io = v / load
        rows.append(
            pd.DataFrame(
                {
                    "vref_v": 95.0,
                    "vc_v": v,
                    "il_a": i,
                    "io_a": io,
                    "iff_a": v * io / 70.0,
                    "episode": e,
                    "load_ohm": load,
                    "s_f": (i < 10.0 * (95.0 - v) + 5.0).astype(int),
                    "s_h": (i < 10.0 * (95.0 - v) + 5.0).astype(int) ^ (io > 5.0).astype(int),
                }
            )
        )
    df = pd.concat(rows, ignore_index=True)
    f = knn_errors(df.assign(s_opt=df["s_f"]), ks=(1,))
    h = knn_errors(df.assign(s_opt=df["s_h"]), ks=(1,))
    err = lambda r, feats: next(x["error"]["1"] for x in r["sets"] if x["features"] == feats)  # noqa: E731
    paper, with_io = ["vref_v", "vc_v", "il_a"], ["vref_v", "vc_v", "il_a", "io_a"]
    assert f["group"] == "episode" and f["groups"] == 6
    assert err(f, paper) < 0.05
    assert err(h, paper) > 0.8 * h["base_rate"] and err(h, with_io) < 0.25 * err(h, paper)


def _grid(rows):
    cols = ("model", "hidden", "seed", "val_accuracy", "passed", "worst_use", "failures")
    return pd.DataFrame([dict(zip(cols, r)) for r in rows])


def test_the_baselines_size_is_chosen_by_the_same_closed_loop_rule_on_its_grid_fits():
    """search.per_model: the MLP's size is the smallest with a grid restart within the margins (its
    restart by the smallest worst use), not BR's size; with none within, the closest candidate's."""
    from boostnet.pipeline.search import _grid_rule

    g = _grid(
        [
            ("mlp", 2, 0, 0.99, False, 3.0, "settling"),
            ("mlp", 2, 1, 0.80, False, 1.5, "sse"),
            ("mlp", 4, 0, 0.70, True, 0.9, ""),
            ("mlp", 4, 1, 0.98, True, 0.4, ""),
            ("mlp", 6, 0, 0.99, True, 0.1, ""),
            ("br", 1, 0, 0.99, True, 0.0, ""),  # another model's rows are not the MLP's
        ]
    )
    r = _grid_rule(g, "mlp")
    assert (r["hidden"], r["seed"], r["passed"]) == (4, 1, True)
    none = g[g["model"] == "mlp"].assign(passed=False)
    r = _grid_rule(none, "mlp")
    assert (r["hidden"], r["seed"], r["passed"]) == (6, 0, False)  # the smallest worst use


def test_train_takes_each_models_own_size_and_an_older_search_gives_every_model_its_hidden(tmp_path):
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline.train import selected_hidden_by_model

    class Inputs:  # what lineage.Inputs gives train: the recorded selected.json
        root = tmp_path

        def __init__(self, doc):
            self.doc = doc

        def json(self, rel, stage):
            return self.doc

    got = selected_hidden_by_model(
        Inputs({"hidden": 2, "hidden_by_model": {"br": 2, "mlp": 5}}), ["br", "mlp"]
    )
    assert {m: h for m, (h, _) in got.items()} == {"br": 2, "mlp": 5}
    assert "hidden_by_model.mlp" in got["mlp"][1]
    old = selected_hidden_by_model(Inputs({"hidden": 3}), ["br", "mlp"])
    assert {m: h for m, (h, _) in old.items()} == {"br": 3, "mlp": 3}
    with pytest.raises(MissingArtifactError, match="hidden_by_model.mlp"):
        selected_hidden_by_model(Inputs({"hidden": 2, "hidden_by_model": {"mlp": 0}}), ["br", "mlp"])
