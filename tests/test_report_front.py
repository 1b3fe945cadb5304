"""The report's claims (issue 32, item 7): the claims the configuration fixes are ``setup`` at every
scale; the computation claim reads the cost stage's measurement."""

from __future__ import annotations

import json
import shutil

import pytest

from boostnet.report import stage
from boostnet.report.artifacts import load_artifacts
from boostnet.report.claims import (
    CONFIG_FIXED,
    TOLERANCES,
    Context,
    evaluate_claims,
)
from boostnet.report.view import EvalView

from .report_fixture import EXPERT, PLANT, write_fixtures
from .stagehelp import make_cfg


def _cfg(data, reports, *extra):
    return make_cfg(
        f"paths.data_dir={data}",
        f"paths.reports_dir={reports}",
        "++report.dpi=40",
        "++report.decision_grid=60",
        *extra,
    )


@pytest.fixture(scope="module")
def arts(tmp_path_factory):
    return write_fixtures(tmp_path_factory.mktemp("artifacts"))


def _claims(art, expert=EXPERT) -> dict:
    cx = Context(
        art=art, ev=EvalView(art.metrics, art.evaluate_meta), expert=expert, plant=PLANT, tol=TOLERANCES
    )
    return {c.key: c for c in evaluate_claims(cx)}


# --- setup at every scale -------------------------------------------------------------------------
@pytest.mark.parametrize("scale", ["ci", "full"])
def test_what_the_configuration_fixes_is_setup_at_every_scale(arts, tmp_path, scale):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    art.simulate_meta["config"]["scale"] = {"name": scale}
    art.split_meta["fractions"] = {"train": 0.6, "val": 0.2, "test": 0.2}
    c = _claims(art)
    # the fixture's numbers are not the paper's (2 001 samples, 5 neurons), yet no verdict on them
    for key in CONFIG_FIXED:
        assert c[key].verdict == "setup", (key, c[key].reason)
    assert c["dataset_rows"].measured == "2 001" and f"(scale {scale})" in c["dataset_rows"].reason
    assert f"search.hidden, scale {scale}" in c["hidden"].reason
    # the paper's own numbers are a setting too: 30 001 samples of a 1.5 s episode
    art.simulate_meta["rows"], art.simulate_meta["scenario"]["duration_s"] = 30001, 1.5
    assert _claims(art)["dataset_rows"].verdict == "setup"
    # a claim on behaviour stays one: the class balance on the configured episode
    assert c["class_balance"].verdict == "differs"


# --- the computation claim reads the cost stage ----------------------------------------------------
def _cost(ann_ops=48.0, mpc_ops=29, ann_ns=(19.5, 20.2, 21.0), mpc_ns=(12.0, 12.7, 13.1)):
    """A cost/decision_cost.json; times (q1, median, q3), min and max far out (one slowed sample)."""

    def ns(t):
        return {"q1": t[0], "median": t[1], "q3": t[2], "min": t[0] / 2, "max": 3 * t[2], "samples": list(t)}

    return {
        "states": {"source": "split/test.parquet", "n": 401},
        "expert": {"horizon": 1, "measured": True, "ops": mpc_ops, "sequences": 2},
        "networks": {
            "br": {
                "hidden": 5,
                "features": ["vref_v", "vc_v", "il_a"],
                "ops": ann_ops,
                "w_tanh": 10,
                "ops_by_tanh_weight": {"1": 30},
                "crossover_horizon_ops": 2,
            }
        },
        "agreement": {"mpc": 1.0, "br": 1.0},
        "decision_time": {
            "compiler": "cc -O2",
            "machine": {"cpu": "Test CPU 9000", "cores": 2, "load_before": [0.5, 0.5, 0.5]},
            "repeats": 3,
            "ns_per_decision": {"mpc": ns(mpc_ns), "br": ns(ann_ns)},
        },
    }


@pytest.mark.parametrize(
    "kw,expected",
    [
        ({}, "not reproduced"),  # dearer in operations (48 vs 29) and in C time beyond the spread
        ({"ann_ops": 20.0, "ann_ns": (5.0, 5.5, 6.0)}, "reproduced"),  # cheaper in both
        ({"ann_ops": 20.0}, "differs"),  # cheaper in operations, dearer in time
        ({"ann_ns": (11.0, 12.5, 13.5)}, "differs"),  # dearer in operations, a tie within the spread
        ({"ann_ops": 20.0, "ann_ns": (12.5, 12.9, 13.0)}, "differs"),  # cheaper ops, tie: not enough
    ],
)
def test_the_computation_claim_follows_the_cost_stage(arts, tmp_path, kw, expected):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    assert _claims(art)["computation"].verdict == "not measured"  # no cost/ (nor bench.json)
    art.cost = _cost(**kw)
    c = _claims(art)["computation"]
    assert c.verdict == expected, c.reason
    t = art.cost["decision_time"]["ns_per_decision"]
    ops = f"ops 29 vs {art.cost['networks']['br']['ops']:.0f}"
    assert (
        ops in c.measured
        and f"vs {t['br']['median']:.1f} [{t['br']['q1']:.1f}–{t['br']['q3']:.1f}] ns" in c.measured
    )
    assert "Test CPU 9000, 2 cores" in c.reason and "the upper quartile of its 3 samples" in c.criterion
    assert c.numbers["measured"] == pytest.approx(29 / art.cost["networks"]["br"]["ops"])


def test_no_c_time_no_verdict(arts, tmp_path):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    art.cost = _cost()
    art.cost["decision_time"] = {"compiler": "no C compiler", "error": "no C compiler", "ns_per_decision": {}}
    c = _claims(art)["computation"]
    assert c.verdict == "not measured" and "C time not measured: no C compiler" in c.reason
    assert "ops 29 vs 48" in c.measured


def test_the_report_uses_the_cost_stage_it_ran(arts, tmp_path):
    """The cost stage on the fixture's networks and test split, then the report: the claim is judged
    from cost/decision_cost.json, its numbers in the table."""
    from boostnet.pipeline.runner import run

    d = tmp_path / "data"
    shutil.copytree(arts, d)
    out = tmp_path / "reports"
    res = run("cost", _cfg(d, out))
    dc = json.loads((d / "cost" / "decision_cost.json").read_text())
    assert dc["expert"]["ops"] == res["expert"]["ops"] == 29 and dc["networks"]["br"]["hidden"] == 5
    rep = stage.run(_cfg(d, out))
    c = next(c for c in rep.claims if c.key == "computation")
    assert c.verdict in ("reproduced", "differs", "not reproduced")
    assert f"N = 1 MPC vs 5-neuron ANN: ops 29 vs {dc['networks']['br']['ops']:.0f}" in c.measured
    br = dc["decision_time"]["ns_per_decision"]["br"]
    assert f"{br['median']:.1f} [{br['q1']:.1f}–{br['q3']:.1f}] ns" in c.measured
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["claims.computation.measured"] == pytest.approx(29 / dc["networks"]["br"]["ops"])
