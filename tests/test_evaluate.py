"""The evaluate stage: long-form artifacts, scenario files by path, recorded failures."""

import json

import numpy as np
import pandas as pd
import pytest

from boostnet.pipeline import evaluate as stage

from .stagehelp import files_under, make_cfg, run_evaluate, run_stage

SHORT = """name: short_step
duration_s: 0.25
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.15, 10.0]]
"""


def test_evaluate_scenario_by_path_and_literal_failure(tmp_path):
    sc = tmp_path / "short.yaml"
    sc.write_text(SHORT)
    cfg = make_cfg(
        f"paths.data_dir={tmp_path}",
        "evaluate.controllers=[mpc,fixed_duty]",
        f"evaluate.scenarios=[{sc},paper_normal]",
        "evaluate.progress=false",
    )
    stage.run(cfg)
    tr = pd.read_parquet(tmp_path / "evaluate" / "traces.parquet")
    me = pd.read_parquet(tmp_path / "evaluate" / "metrics.parquet")
    for c in ("controller", "scenario", "t_s", "vref_v", "vc_v", "il_a", "s", "load_ohm"):
        assert c in tr.columns
    assert list(me.columns) == ["controller", "scenario", "segment", "metric", "value"]
    assert set(tr["scenario"]) == {"short_step", "paper_normal"}
    assert (tr.query("scenario == 'short_step'").groupby("controller").size() == 5001).all()
    m = me.set_index(["controller", "scenario", "segment", "metric"])["value"]
    assert set(me.query("controller == 'mpc' and scenario == 'short_step'")["segment"]) == {0, 1}
    for name in (
        "settling_time_s",
        "overshoot_pct",
        "undershoot_pct",
        "steady_state_error_v",
        "ripple_pp_v",
        "iae_vs",
        "switching_freq_hz",
        "peak_il_a",
    ):
        assert np.isfinite(m[("mpc", "paper_normal", 0, name)])
    assert abs(m[("mpc", "paper_normal", 0, "steady_state_error_v")]) <= 0.1
    assert m[("mpc", "paper_normal", 0, "settling_time_s")] <= 0.1
    assert m[("mpc", "paper_normal", 0, "failed_to_boost")] == 0.0
    lit = json.loads((tmp_path / "evaluate" / "paper_literal.json").read_text())
    assert lit["boosted"] is False and lit["switch_on_share"] == 0.0 and lit["vc_final_v"] < lit["vin_v"]


def test_paper_literal_expert_recorded_as_failing(tmp_path):
    cfg = make_cfg(
        f"paths.data_dir={tmp_path}",
        "expert=paper_literal",
        "evaluate.controllers=[mpc]",
        "evaluate.scenarios=[paper_normal]",
        "evaluate.progress=false",
        "evaluate.literal_check=false",
    )
    stage.run(cfg)
    me = pd.read_parquet(tmp_path / "evaluate" / "metrics.parquet").set_index(["segment", "metric"])["value"]
    assert me[(0, "failed_to_boost")] == 1.0
    assert np.isnan(me[(0, "settling_time_s")])


def test_divergence_is_recorded_not_raised(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text(SHORT.replace("0.25", "0.1").replace("[[0.0, 20.0], [0.15, 10.0]]", "[[0.0, .inf]]"))
    # Open loop on a lossless, unloaded 100 uF plant: every period pumps energy into the output
    # (it passes 200 V within 20 ms), so a 200 V bound marks the run diverged.
    cfg = make_cfg(
        f"paths.data_dir={tmp_path}",
        "plant=paper_100uF",
        "plant.rl_ohm=0.0",
        "evaluate.controllers=[fixed_duty]",
        "controllers.fixed_duty.duty=0.5",
        f"evaluate.scenarios=[{sc}]",
        "evaluate.progress=false",
        "evaluate.literal_check=false",
        "evaluate.diverge_v=200",
    )
    meta = stage.run(cfg)
    assert meta["diverged"]["fixed_duty"]["short_step"] is True
    me = pd.read_parquet(tmp_path / "evaluate" / "metrics.parquet").set_index(["segment", "metric"])["value"]
    assert me[(0, "diverged")] == 1.0
    # the run ends non-finite (recorded, not raised): its steady-state figures are NaN, not 0 V
    assert np.isnan(me[(0, "steady_state_error_v")]) and np.isnan(me[(0, "ripple_pp_v")])


@pytest.mark.parametrize(
    "override,needle",
    [
        ("evaluate.controllers=[mpc,bogus]", "ann_br"),
        ("evaluate.scenarios=[nope]", "paper_normal"),
    ],
)
def test_bad_evaluate_input(tmp_path, override, needle):
    out = tmp_path / "data"
    r = run_stage("evaluate", f"paths.data_dir={out}", override, cwd=tmp_path)
    assert r.returncode == 2 and needle in r.stderr and files_under(out) == []


def test_missing_network_names_train_stage(tmp_path):
    out = tmp_path / "data"
    r = run_stage("evaluate", f"paths.data_dir={out}", "evaluate.controllers=[ann_br]", cwd=tmp_path)
    assert r.returncode == 2 and "train" in r.stderr and files_under(out) == []


def test_every_restart_network_runs_in_closed_loop(tmp_path):
    """evaluate/replicates.parquet: each train/<model>/restarts/<seed>/ network on the first paper
    scenario, segment metrics per seed; the kept network's row equals its run in metrics.parquet."""
    import shutil

    import pandas as pd

    from boostnet.pipeline import evaluate

    from .report_fixture import record_lineage, write_fixtures
    from .stagehelp import make_cfg

    d = write_fixtures(tmp_path / "data")
    for seed in (0, 1):  # the kept network as restart 0, and a copy as restart 1
        shutil.copytree(
            d / "train" / "br",
            d / "train" / "br" / "restarts" / str(seed),
            ignore=shutil.ignore_patterns("restarts"),
        )
    record_lineage(d, ("train",))
    evaluate.run(
        make_cfg(
            f"paths.data_dir={d}",
            f"paths.reports_dir={tmp_path / 'r'}",
            "evaluate.controllers=[ann_br]",
            "evaluate.scenarios=[paper_normal]",
            "evaluate.literal_check=false",
            "evaluate.progress=false",
        )
    )
    rep = pd.read_parquet(d / "evaluate" / "replicates.parquet")
    assert sorted(rep.seed.unique()) == [0, 1] and set(rep.model) == {"br"}
    met = pd.read_parquet(d / "evaluate" / "metrics.parquet")
    for seed in (0, 1):
        for metric in ("settling_time_s", "mpc_agreement"):
            a = rep[(rep.seed == seed) & (rep.metric == metric) & (rep.segment == 0)].value.iloc[0]
            b = met[(met.controller == "ann_br") & (met.metric == metric) & (met.segment == 0)].value.iloc[0]
            assert a == b or (a != a and b != b)


def test_runs_that_end_a_segment_outside_the_band_are_named():
    """The stage's summary line counts runs that do not regulate, not only diverged ones: a
    segment whose steady-state error exceeds band x that segment's Vref (or is NaN)."""
    import pandas as pd

    from boostnet.pipeline.evaluate import unregulated
    from boostnet.scenario import parse_scenario

    sc = parse_scenario(
        {"name": "steps", "duration_s": 0.2, "vref_v": [[0.0, 95.0], [0.1, 100.0]], "load_ohm": [[0.0, 20.0]]}
    )
    rows = [
        ("ok", 0, 1.8), ("ok", 1, -1.9),  # within 2 % of 95 V and of 100 V
        ("off", 0, 0.5), ("off", 1, -2.1),  # 2.1 V > 2 % of 100 V
        ("nan", 0, float("nan")), ("nan", 1, 0.0),
    ]  # fmt: skip
    m = pd.DataFrame(
        [{"controller": c, "scenario": "steps", "segment": g, "metric": "steady_state_error_v", "value": v}
         for c, g, v in rows]
    )  # fmt: skip
    assert unregulated(m, [sc], 0.02) == ["off on steps", "nan on steps"]
    assert unregulated(m, [sc], 0.03) == ["nan on steps"]


def test_a_single_scenario_path_is_a_one_element_list(tiny, tmp_path):
    from boostnet.pipeline import settings

    st = settings.load(make_cfg(f"evaluate.scenarios={tiny.name}", "evaluate.controllers=mpc"))
    assert st.evaluate.scenarios == [tiny.name] and st.evaluate.controllers == ["mpc"]
    plain = tmp_path / "plain.yaml"  # no brackets and no quoting: a path Hydra takes as one string
    plain.write_text(tiny.read_text())
    m = run_evaluate(tmp_path, str(plain), "mpc", data="d")
    assert set(m["scenario"]) == {"tiny_step"} and set(m["controller"]) == {"mpc"}
