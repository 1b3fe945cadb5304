"""The expert study's quick run (bench/expert_study.py): files, columns, the verdict and the figure."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from boostnet.controllers import MPC
from boostnet.errors import ConfigError
from boostnet.simulation import simulate

expert_study = pytest.importorskip("bench.expert_study")

PARAM_COLUMNS = {
    "plant",
    "config",
    "expert",
    "horizon",
    "blocking",
    "span_ms",
    "n_sequences",
    "weight_by_length",
    "w_v",
    "w_i",
    "load_feedforward",
    "i_limit_a",
    "search",
}
LONG_COLUMNS = {"scenario", "segment", "metric", "value"}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from boostnet.controllers.mpc_long_c import _library

    try:
        _library()
    except ConfigError as exc:
        pytest.skip(str(exc))
    out = tmp_path_factory.mktemp("study")
    assert expert_study.main(["--out", str(out), "--quick"]) == 0
    return out


def test_files_exist(study):
    for name in ("expert_study.parquet", "expert_study.json", "expert_study.md", "figures/expert_pareto.png"):
        assert (study / name).is_file(), name
    assert (study / "figures" / "expert_pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_parquet_columns_and_parameters(study):
    df = pd.read_parquet(study / "expert_study.parquet")
    assert PARAM_COLUMNS | LONG_COLUMNS <= set(df.columns)
    assert {"settling_time_s", "steady_state_error_v", "peak_il_a", "ripple_pp_v"} <= set(df.metric)
    one = df.drop_duplicates("config").set_index("config")
    assert (one["n_sequences"] == 2 ** one["horizon"]).all()
    # span = the expanded blocks' periods x 50 us
    for cfg, row in one.iterrows():
        blocks = [int(b) for b in row["blocks"].split("-")]
        assert len(blocks) == row["horizon"]
        assert math.isclose(row["span_ms"], sum(blocks) * 0.05), cfg
    assert not df.duplicated(["plant", "config", "scenario", "segment", "metric"]).any()


def recomputed_verdicts(df: pd.DataFrame) -> dict:
    """The rule stated in the files, recomputed from the long-form table alone."""
    out = {}
    for (plant, cfg), g in df.groupby(["plant", "config"]):
        w = g.pivot(index=["scenario", "segment"], columns="metric", values="value")
        sse = w["steady_state_error_v"].abs()
        settle, peak = w["settling_time_s"], w["peak_il_a"]
        ok = (sse <= 0.1) & (settle <= 0.1) & (peak <= 40.0)  # NaN (never / diverged) fails
        out[(plant, cfg)] = bool(ok.all())
    return out


def test_regulates_flag_is_the_stated_rule(study):
    df = pd.read_parquet(study / "expert_study.parquet")
    doc = json.loads((study / "expert_study.json").read_text())
    assert doc["rule_tolerances"] == {"abs_sse_max_v": 0.1, "settling_max_s": 0.1, "peak_il_max_a": 40.0}
    assert "0.1 V" in doc["rule"] and "0.1 s" in doc["rule"] and "40 A" in doc["rule"]
    want = recomputed_verdicts(df)
    got = {(p, r["config"]): r["regulates"] for p, v in doc["plants"].items() for r in v["configs"]}
    assert got == want
    # the quick grid has both verdicts, so the check above is not vacuous
    assert set(got.values()) == {True, False}
    for v in doc["plants"].values():
        regulating = [r for r in v["configs"] if r["regulates"]]
        cheapest = v["cheapest_regulating"]
        if not regulating:
            assert cheapest is None
        else:
            best = min(regulating, key=lambda r: r["c_bnb_ns"])
            assert cheapest["config"] == best["config"]
        ns = [r["c_bnb_ns"] for r in v["configs"]]
        assert ns == sorted(ns)  # sorted by C bnb cost
    md = (study / "expert_study.md").read_text()
    assert "<= 0.1 V" in md and "Cheapest regulating" in md


def test_reference_row_and_costs(study):
    doc = json.loads((study / "expert_study.json").read_text())
    rows = doc["plants"]["paper"]["configs"]
    ref = [r for r in rows if r["config"] == expert_study.REF_ID]
    assert len(ref) == 1
    ref = ref[0]
    assert ref["expert"] == "mpc_n1_current_reference" and ref["horizon"] == 1 and ref["w_v"] == 0
    assert ref["nodes_bnb"] == ref["nodes_enumerate"] == 2
    for r in rows:
        assert r["nodes_enumerate"] == 2 ** (r["horizon"] + 1) - 2
        assert 0 < r["nodes_bnb"] <= r["nodes_enumerate"]
        for k in ("c_bnb_ns", "c_enumerate_ns", "numpy_ns"):
            assert r[k] > 0
        assert len(r["timing"]["c_bnb"]["ns_samples"]) >= 3
        assert math.isclose(r["ops_bnb"], r["nodes_bnb"] * r["ops_per_node"])
    assert "| `N1_current_ref` |" in (study / "expert_study.md").read_text()


def test_reference_config_is_mpc_n1():
    """The study's reference is MPC(horizon=1, cost=current_reference), decision for decision."""
    sc = expert_study.scenarios(True)
    short = [s.truncated(0.02) for s in sc]
    plant = expert_study.PLANTS["paper"]
    a = simulate(short, MPC(horizon=1, cost="current_reference"), plant)
    try:
        b = simulate(short, expert_study.REFERENCE.controller("bnb"), plant)
    except ConfigError as exc:
        pytest.skip(str(exc))
    np.testing.assert_array_equal(a.s, b.s)


def test_ops_count_and_pareto_front():
    cfg = expert_study.Config(10, (1, 20), weight_by_length=True)
    # one OFF piece: 21 + 4 ON + 2 x (4 + 1 + 1 + 2) + 5 search = 46 per pair
    assert expert_study.ops_per_pair(cfg.controller(), 1) == 46
    assert expert_study.ops_per_pair(cfg.controller(), 2) == 67
    front = expert_study.pareto_front([(1, 5.0), (2, 3.0), (3, 4.0), (4, float("nan")), (5, 1.0)])
    assert front == [(1, 5.0), (2, 3.0), (5, 1.0)]
