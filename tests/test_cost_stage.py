"""The cost stage (part of make all): operations and C time per decision of the expert MPC and the
trained networks, under lineage; the times masked from the hashes, everything else deterministic."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from boostnet import decision_cost as dc
from boostnet.pipeline.lineage import content_sha256

from .report_fixture import PLANT, write_fixtures
from .stagehelp import make_cfg

CR = dict(cost="current_reference", k_a_per_v=10.0, i_bias_a=6.5, i_max_a=40.0, load_feedforward=False)


@pytest.fixture(scope="module")
def arts(tmp_path_factory):
    return write_fixtures(tmp_path_factory.mktemp("artifacts"))


def _states(n=400, seed=0):
    """States over the whole range, the diode's discontinuous mode (i = 0) and an open load included."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame(
        {
            "vref_v": np.full(n, 95.0),
            "vc_v": rng.uniform(70.0, 100.0, n),
            "il_a": np.r_[np.zeros(40), rng.uniform(0.0, 40.0, n - 40)],
            "load_ohm": rng.choice([10.0, 20.0, np.inf], n),
            "vin_v": np.full(n, 70.0),
        }
    )


def test_operation_counts():
    assert [dc.mpc_ops(n) for n in (1, 2, 3)] == [29, 87, 203]  # 29 (2^N - 1)
    assert dc.mpc_ops(2, load_feedforward=True) == 32 * 3  # v^2 g / Vin: 3 more per expansion
    assert dc.mpc_ops(1, "paper_literal") == 24  # no current reference
    assert dc.ann_ops(2) == 9 + 12 + 4 + 3 + 20  # 3d + 2dh + 2h + 3 + 10 per tanh
    assert dc.expert_ops({"cost": "voltage", "horizon": 10}) is None


@pytest.mark.parametrize(
    "expert,least",
    [
        (dict(CR, horizon=1), 1.0),
        (dict(CR, horizon=4), 1.0),
        (dict(CR, horizon=2, k_a_per_v=0.1, load_feedforward=True), 1.0),
        # eq. (6): the C clamps the diode at the period's end, the project finds where it turns off
        (dict(cost="paper_literal", horizon=3), 0.99),
    ],
)
def test_the_c_expert_decides_as_the_project_mpc(expert, least):
    r = dc.measure(expert, PLANT, _states(), {}, repeats=2)
    assert r["expert"]["ops"] == dc.mpc_ops(
        expert["horizon"], expert["cost"], expert.get("load_feedforward", False)
    )
    assert r["agreement"]["mpc"] >= least
    t = r["decision_time"]["ns_per_decision"]["mpc"]
    assert t["min"] <= t["q1"] <= t["median"] <= t["q3"] <= t["max"] and len(t["samples"]) == 2


def test_the_stage_writes_counts_and_times_under_lineage(arts, tmp_path):
    from boostnet.pipeline.runner import run

    d = tmp_path / "data"
    shutil.copytree(arts, d)
    cfg = make_cfg(f"paths.data_dir={d}", f"paths.reports_dir={tmp_path / 'reports'}")
    run("cost", cfg)
    f, meta = d / "cost" / "decision_cost.json", d / "cost" / "meta.json"
    doc, m1 = json.loads(f.read_text()), meta.read_bytes()
    test = pd.read_parquet(d / "split" / "test.parquet")
    assert doc["states"] == {"source": "split/test.parquet", "n": len(test), "rows_of_split": len(test)}
    assert doc["expert"]["ops"] == 29 and doc["expert"]["horizon"] == 1
    for model in ("br", "mlp"):
        net = doc["networks"][model]
        assert net["ops"] == dc.ann_ops(net["hidden"]) and net["in_c"]
        assert doc["agreement"][model] == 1.0  # the C network decides as boostnet.network.decide
        t = doc["decision_time"]["ns_per_decision"][model]
        assert 0 < t["min"] <= t["q1"] <= t["median"] <= t["q3"] <= t["max"]
        assert len(t["samples"]) == dc.REPEATS
    assert doc["agreement"]["mpc"] == 1.0
    m = doc["decision_time"]["machine"]
    assert m["cpu"] and m["cores"] and "cc" in doc["decision_time"]["compiler"]
    # lineage vouches for everything but the times: an edited count is caught, a re-measured time not
    rec = json.loads(m1)["outputs"]["cost/decision_cost.json"]
    assert rec == content_sha256(f.name, f.read_bytes())
    other = json.loads(f.read_text())
    other["decision_time"]["ns_per_decision"]["br"]["median"] *= 2
    assert content_sha256(f.name, json.dumps(other).encode()) == rec
    other["expert"]["ops"] = 28
    assert content_sha256(f.name, json.dumps(other).encode()) != rec
    # a second run measures again: other times, the same meta.json byte for byte
    run("cost", cfg)
    assert meta.read_bytes() == m1


def test_without_a_compiler_the_counts_remain(monkeypatch):
    monkeypatch.setattr(dc, "compiler", lambda: None)
    r = dc.measure(dict(CR, horizon=1), PLANT, _states(50), {})
    assert r["decision_time"]["error"] == "no C compiler" and r["decision_time"]["ns_per_decision"] == {}
    assert r["expert"]["ops"] == 29 and "agreement" not in r


def test_the_long_expert_is_make_long_s():
    r = dc.measure({"cost": "voltage", "horizon": 10, "name": "mpc_long"}, PLANT, _states(50), {})
    assert r["expert"]["measured"] is False and "bench.expert_cost" in r["expert"]["why"]
    assert "mpc" not in r["decision_time"]["ns_per_decision"]
