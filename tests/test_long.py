"""make long (variant=long): the paper's pipeline on the long-horizon voltage MPC, at ci scale,
end to end in this process: the expert in closed loop, eq. (6) at two short horizons, the decision
cost of the imitating network against both experts, and the report's rows on them."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
import pytest

from boostnet.pipeline import settings
from boostnet.pipeline.runner import run

from .stagehelp import make_cfg


def test_variant_long_composes_the_long_expert_and_leaves_the_default_alone():
    long = settings.load(make_cfg("variant=long"))
    assert long.expert.cost == "voltage" and long.expert.name == "mpc_long"
    assert long.expert.blocking == [1, 25] and long.expert.horizon == 8 and long.expert.i_limit_a == 40.0
    assert long.evaluate.literal_horizons == [1, 10]
    assert long.evaluate.scenarios == ["paper_normal", "paper_load_disconnect", "paper_load_double"]
    default = settings.load(make_cfg())
    assert default.expert.cost == "current_reference" and default.expert.blocking is None
    assert default.evaluate.literal_horizons == [1]
    # scale=ci still shortens the long variant's data (it comes after the variant)
    assert settings.load(make_cfg("variant=long", "scale=ci")).simulate.duration_s == 0.3


@pytest.fixture(scope="module")
def long_ci(tmp_path_factory):
    # BOOSTNET_CI_LONG (CI): the folder of a `make long` at scale=ci that CI ran before the suite
    # (LONG_DATA=<it>/data, LONG_REPORTS=<it>/reports): these tests check its artifacts instead of
    # making the same long chain a second time.
    ci = os.environ.get("BOOSTNET_CI_LONG")
    if ci:
        from boostnet.report.provenance import read_vouched_json

        root = Path(ci)
        meta = json.loads((root / "data" / "evaluate" / "meta.json").read_text())
        assert meta["config"]["expert"]["name"] == "mpc_long", meta["config"]["expert"]
        assert meta["config"]["scale"]["name"] == "ci", meta["config"]["scale"]
        cost, _, problem = read_vouched_json(root / "reports" / "decision_cost.json")
        assert cost is not None, problem
        return root, cost
    root = tmp_path_factory.mktemp("long")
    args = (
        "variant=long",
        "scale=ci",
        f"paths.data_dir={root}/data",
        f"paths.reports_dir={root}/reports",
        "simulate.progress=false",
        "evaluate.controllers=[mpc,ann_br,ann_mlp]",
    )
    for stage in ("simulate", "split", "search", "train", "evaluate"):
        run(stage, make_cfg(*args))
    from bench import expert_cost

    (root / "reports").mkdir(exist_ok=True)
    cost = expert_cost.run(root / "data", repeats=1)
    from boostnet.report.provenance import write_vouched_json

    write_vouched_json(cost, root / "reports" / "decision_cost.json")  # as bench.expert_cost writes it
    run("report", make_cfg(*args))
    return root, cost


def test_the_long_expert_regulates_in_closed_loop_within_its_current_limit(long_ci):
    root, _ = long_ci
    m = pd.read_parquet(root / "data" / "evaluate" / "metrics.parquet")
    mpc = m[(m.controller == "mpc") & (m.scenario == "paper_normal") & (m.segment == 0)].set_index("metric")[
        "value"
    ]
    assert abs(mpc["steady_state_error_v"]) <= 0.1 and mpc["settling_time_s"] <= 0.1
    tr = pd.read_parquet(root / "data" / "evaluate" / "traces.parquet")
    assert tr[tr.controller == "mpc"]["il_a"].max() <= 40.0


def test_eq6_fails_at_short_horizons_and_the_report_says_so_per_horizon(long_ci):
    root, _ = long_ci
    lit = json.loads((root / "data" / "evaluate" / "paper_literal.json").read_text())
    assert [r["horizon"] for r in lit["by_horizon"]] == [1, 10]
    assert [r["span_ms"] for r in lit["by_horizon"]] == [0.05, 0.5]
    assert not any(r["boosted"] for r in lit["by_horizon"])
    claims = {c["key"]: c for c in json.loads((root / "reports" / "claims.json").read_text())["claims"]}
    assert claims["literal"]["verdict"] == claims["literal_N10"]["verdict"] == "not reproduced"
    assert claims["literal_long"]["verdict"] == "reproduced"


def test_decision_cost_against_both_experts_is_measured_and_judged(long_ci):
    root, cost = long_ci
    ex = cost["expert_long"]
    assert ex["nodes_bnb"] < ex["nodes_enumerate"] == 2 ** (ex["config"]["horizon"] + 1) - 2
    assert ex["c_bnb_ns"] > 0 and cost["expert_n1"]["c_ns"] > 0 and cost["networks"]["br"]["c_ns"] > 0
    claims = {c["key"]: c for c in json.loads((root / "reports" / "claims.json").read_text())["claims"]}
    assert claims["computation"]["verdict"] != "not measured"
    # the N = 1 law costs a few ns: a network of any size cannot lighten it
    assert claims["computation_n1"]["verdict"] == "not reproduced"
    assert "search_resolves" in claims
