"""Smoke test of the benchmarks: the scalar baseline is the same model, and the quick run is well formed.

No speed is asserted: timings depend on the machine and its load.
"""

import json
import math

import numpy as np
import pytest

from bench import check_table, is_stat
from bench import scalar_plant as sp
from bench.run import SECTIONS
from boostnet.controllers import MPC
from boostnet.plant import ModeMaps, PlantParams, step_switch
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate

from .conftest import PAPER, PAPER_100UF

T_S = 50e-6


@pytest.mark.parametrize("model", [PAPER, PAPER_100UF], ids=["100mF", "100uF"])
@pytest.mark.parametrize(
    "r_ohm,v0,i0",
    [(20.0, 70.0, 0.0), (450.0, 100.0, 5.0), (math.inf, 96.0, 1.0)],
    ids=["ccm_startup", "dcm", "open_circuit"],
)
def test_scalar_closed_loop_equals_simulator(model, r_ohm, v0, i0):
    n = 300
    sc = parse_scenario(
        dict(
            name="s",
            duration_s=n * T_S,
            vref_v=[[0, 95.0]],
            load_ohm=[[0, r_ohm]],
            initial=dict(vc_v=v0, il_a=i0),
        )
    )
    res = simulate([sc], MPC(), model)
    g = 0.0 if math.isinf(r_ohm) else 1.0 / r_ohm
    ti, tv, tu = sp.run_mpc(
        model["l_h"], model["c_f"], model["rl_ohm"], g, 70.0, 95.0, n, i0, v0, t_s=T_S, trace=True
    )
    np.testing.assert_array_equal(np.array(tu), res.s[:n, 0])
    np.testing.assert_allclose(ti, res.il_a[:, 0], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(tv, res.vc_v[:, 0], rtol=1e-12, atol=1e-10)


def test_scalar_step_equals_vectorised_step():
    rng = np.random.default_rng(3)
    b = 400
    p = PlantParams.broadcast(b, 10e-3, 100e-6, 0.08)
    g = rng.uniform(0.0, 0.05, b)
    vin = np.full(b, 70.0)
    i, v = rng.uniform(0.0, 3.0, b), rng.uniform(70.0, 120.0, b)
    maps = ModeMaps.build(p, g, T_S)
    dcm_seen = False
    for u in (0.0, 1.0):
        i_v, v_v = step_switch(i, v, np.full(b, u), vin, maps, p, g, T_S)
        dcm_seen |= bool(u == 0.0 and np.any((i_v == 0.0) & (i > 0.0)))
        for k in range(b):
            m = sp.maps(10e-3, 100e-6, 0.08, g[k], T_S)
            i_s, v_s = sp.step_switch(i[k], v[k], int(u), 70.0, m, 10e-3, 100e-6, 0.08, g[k], T_S)
            assert i_s == pytest.approx(i_v[k], rel=1e-10, abs=1e-10)
            assert v_s == pytest.approx(v_v[k], rel=1e-12)
    assert dcm_seen  # the DCM branch (diode turn-off inside the period) was exercised


def test_operation_counts():
    from bench.bench_decision import ann_ops, crossover, mpc_ops

    assert mpc_ops(1) == 29 and mpc_ops(3) == 29 * 7
    assert ann_ops(15, w_tanh=1) == 9 + 90 + 15 + 30 + 3
    assert crossover({1: 10, 2: 30, 3: 90}, 50) == 3
    assert crossover({1: 10}, 50) is None


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    from bench.run import main

    out = tmp_path_factory.mktemp("bench")
    rc = main(["--quick", "--out", str(out)])
    return rc, out


def test_quick_run_writes_well_formed_tables(quick_run):
    rc, out = quick_run
    assert rc == 0
    doc = json.loads((out / "bench.json").read_text())
    assert set(doc["sections"]) == set(SECTIONS)  # every section ran and wrote its table
    for key, t in doc["sections"].items():
        assert "error" not in t, (key, t.get("error"))
        check_table(t)
        assert len(t["load_after"]) == 3
    assert doc["sections"]["pipeline"]["summary"]["skipped"].startswith("skipped")
    for key in ("sim", "accuracy", "trainer", "decision", "scaling", "long"):
        assert doc["sections"][key]["rows"], key
    from boostnet import ngspice

    assert bool(doc["sections"]["peers_ngspice"]["rows"]) == ngspice.available()  # rows where ngspice runs
    # the long expert's data: the simulate stage's own time, 0.1 s of data in quick mode, of each of
    # variant=long's 8 episodes, every second sample: 8 x 1001
    assert doc["sections"]["long"]["rows"][0][1] == "8008 samples"
    # every timed cell carries its spread
    timed = [c for t in doc["sections"].values() for r in t["rows"] for c in r if is_stat(c)]
    assert timed and all(c["min"] <= c["median"] <= c["max"] for c in timed if c["n"])
    md = (out / "bench.md").read_text()
    assert "Load average" in md and "| B |" in md
    assert (out / "figures" / "decision_cost.png").stat().st_size > 1000


def test_quick_run_decision_summary(quick_run):
    _, out = quick_run
    dc = json.loads((out / "bench.json").read_text())["decision_cost"]
    for k in (
        "mpc_us",
        "ann_numpy_us",
        "ann_flops",
        "mpc_flops",
        "crossover_horizon_flops",
        "crossover_horizon_time",
        "budget_us",
        "verdict",
    ):
        assert k in dc, k
    assert dc["mpc_flops"]["1"] == 29
    # the verdict states the measured side, whichever it is
    ann_first = "at the paper's horizon N = 1, in operations the ANN is cheaper"
    assert dc["verdict"].startswith(ann_first) == dc["ann_cheaper_than_mpc_N1_flops"]
    assert dc["ann_flops"] > dc["mpc_flops"]["1"]  # at N = 1 the MPC needs fewer operations
    assert all(v == 1.0 for v in dc["agreement_with_project_controllers"].values())


def test_scalar_agreement_reported(quick_run):
    _, out = quick_run
    agree = json.loads((out / "bench.json").read_text())["sections"]["sim"]["summary"]["agreement"]
    assert agree["max_abs_dv_v"] < 1e-8 and agree["max_abs_di_a"] < 1e-8


def test_render_rewrites_markdown_from_json(quick_run, tmp_path):
    from bench.run import main

    _, out = quick_run
    doc = json.loads((out / "bench.json").read_text())
    assert doc["commit"]  # the measured commit is recorded ("?" outside git)
    (tmp_path / "copy").mkdir()
    (tmp_path / "copy" / "bench.json").write_text((out / "bench.json").read_text())
    assert main(["--render", "--out", str(tmp_path / "copy")]) == 0  # e.g. bench/results/
    md = (tmp_path / "copy" / "bench.md").read_text()
    assert md == (out / "bench.md").read_text() and f"commit {doc['commit']}" in md
    assert main(["--render", "--out", str(tmp_path / "missing")]) == 2
    assert not (tmp_path / "missing" / "bench.md").exists()


def test_only_keeps_the_commit_of_the_sections_it_does_not_rerun(quick_run, tmp_path):
    from bench.run import main

    _, out = quick_run
    doc = json.loads((out / "bench.json").read_text())
    doc["commit"] = "0000000"
    for t in doc["sections"].values():
        t.pop("commit", None)
    (tmp_path / "bench.json").write_text(json.dumps(doc))
    assert main(["--quick", "--only", "sim", "--out", str(tmp_path)]) == 0
    merged = json.loads((tmp_path / "bench.json").read_text())
    assert merged["sections"]["accuracy"]["commit"] == "0000000"
    assert merged["sections"]["sim"]["commit"] == merged["commit"] != "0000000"
    assert "commit 0000000." in (tmp_path / "bench.md").read_text()


def test_pipeline_rows_aggregate_repeats():
    from bench.bench_pipeline import row

    runs = [
        {"rc": 0, "stages_run": ["simulate"], "wall_s": w, "max_rss_mb": m, "tree_rss_peak_mb": 2 * m}
        for w, m in ((3.0, 100.0), (1.0, 300.0), (2.0, 200.0))
    ]
    r = row("make all", runs, "<= 60 s", True)
    assert r[1] == 0 and r[2] == "simulate"
    assert (r[3]["median"], r[3]["min"], r[3]["max"], r[3]["n"]) == (2.0, 1.0, 3.0, 3)
    assert r[4] == 300.0 and r[5] == 600.0
    assert row("x", [dict(runs[0], rc=2), runs[1]], "", False)[1] == 2  # the worst exit status
