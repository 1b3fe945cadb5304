"""Issue 9: the generalising dataset, DAgger end to end, and dataset=paper unchanged (all fast)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from boostnet import artifact_io, network
from boostnet import dataset as D
from boostnet.controllers import make_expert
from boostnet.controllers.ann import ANNController
from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario, parse_scenario
from boostnet.simulation import simulate

from .conftest import PAPER, SCENARIO_DIR
from .stagehelp import ROOT, make_cfg

# The general dataset's settings as shipped (conf/dataset/general.yaml): the one place of its values.
GENERAL = OmegaConf.to_container(make_cfg("dataset=general").dataset)

EXPERT = {
    "horizon": 1,
    "cost": "current_reference",
    "k_a_per_v": 3.0,
    "i_bias_a": 6.5,
    "i_max_a": 40.0,
    "load_feedforward": True,
}


def cfg_with(*overrides: str):
    """Compose with the dataset/dagger groups whether or not conf/config.yaml lists them yet."""
    base = make_cfg()
    extra = [] if "dataset" in base else ["+dataset=general"]
    extra += [] if "dagger" in base else ["+dagger=default"]
    ov = list(overrides)
    if extra and "dataset=general" in ov:
        ov.remove("dataset=general")
    elif not extra and "dataset=general" not in ov:
        extra = ["dataset=general"]
    return make_cfg(*extra, *ov)


# ---------------------------------------------------------------------------------------------
# the generator
# ---------------------------------------------------------------------------------------------
def test_generator_ranges_and_seeding():
    spec = dict(GENERAL, episodes=200)
    eps = D.draw_episode_dicts(spec, PAPER, np.random.default_rng(7))
    assert len(eps) == 200 and len({e["name"] for e in eps}) == 200
    starts = 0
    kinds = {"cpl": 0, "pulsed": 0}
    for e in eps:
        vin = e["vin_v"][0][1]
        assert 60.0 <= vin <= 80.0
        assert len(e["vref_v"]) == spec["vref_levels"]
        for _, v in e["vref_v"]:
            assert 80.0 <= v <= 120.0 and v >= vin + spec["min_boost_v"]
        sc = parse_scenario(e)  # the schema accepts every draw (Vref above Vin, sorted steps, ...)
        if "load_w" in e and e["load_ohm"] == [[0.0, math.inf]]:  # a CPL episode: the powers as load_w
            kinds["cpl"] += 1
            assert len(e["load_w"]) == spec["load_levels"]
            assert all(0.0 <= p <= 1500.0 for _, p in e["load_w"])
            assert e["load_cutout_v"] == pytest.approx(D.CUTOUT_OF_VIN * vin)
            continue
        assert len(e["load_ohm"]) == spec["load_levels"]
        if "load_w" in e:  # pulsed: 5 ms constant-power pulses every 50 ms on the resistor steps
            kinds["pulsed"] += 1
            on = [(t, p) for t, p in e["load_w"] if p > 0]
            assert on and np.allclose([t for t, _ in on], D.PULSE_EVERY_S * np.arange(1, len(on) + 1))
            assert len({p for _, p in on}) == 1 and 0.0 < on[0][1] <= 1500.0
            assert sc.load_w.at(on[0][0] + D.PULSE_S) == 0.0
        for t, r in e["load_ohm"]:
            p = 0.0 if math.isinf(r) else sc.vref_v.at(t) ** 2 / r
            assert 0.0 <= p <= 1500.0 + 1e-9
        assert 0.8 * PAPER["l_h"] <= e["plant"]["l_h"] <= 1.2 * PAPER["l_h"]
        assert 0.8 * PAPER["c_f"] <= e["plant"]["c_f"] <= 1.2 * PAPER["c_f"]
        vc0, il0 = e["initial"]["vc_v"], e["initial"]["il_a"]
        if vc0 == vin and il0 == 0.0:
            starts += 1
        else:
            assert vin <= vc0 <= 1.02 * e["vref_v"][0][1] and 0.0 <= il0 <= spec["i0_max_a"]
    assert 0.1 < starts / len(eps) < 0.4  # startup_share 0.25
    for k in kinds:  # cpl_share, pulsed_share 0.2 each: 40 of 200 expected, sd 5.7
        assert 0.1 < kinds[k] / len(eps) < 0.3, kinds
    # spread: the draws cover the ranges, not one corner
    vins = [e["vin_v"][0][1] for e in eps]
    assert min(vins) < 62 and max(vins) > 78
    # seeding
    assert D.draw_episode_dicts(spec, PAPER, np.random.default_rng(7)) == eps
    assert D.draw_episode_dicts(spec, PAPER, np.random.default_rng(8)) != eps


def test_microgrid_shares_zero_draw_the_resistor_only_episodes():
    """With cpl_share = pulsed_share = 0 no extra number is drawn: the episodes are the resistor-only
    generator's. Its draws, in its order, rebuilt here: Vin, Vrefs, powers, L/C factors, start, (u_v, u_i)."""
    spec = dict(GENERAL, episodes=20, cpl_share=0.0, pulsed_share=0.0)
    eps = D.draw_episode_dicts(spec, PAPER, np.random.default_rng(3))
    assert not any("load_w" in e for e in eps)
    rng = np.random.default_rng(3)
    for e in eps:
        vin = float(rng.uniform(*spec["vin_v"]))
        lo = max(spec["vref_v"][0], vin + spec["min_boost_v"])
        vrefs = [float(rng.uniform(lo, spec["vref_v"][1])) for _ in range(spec["vref_levels"])]
        rng.uniform(*spec["load_w"], size=spec["load_levels"])
        rng.uniform(size=2)
        rng.uniform()
        rng.uniform(size=2)
        assert e["vin_v"] == [[0.0, vin]] and [v for _, v in e["vref_v"]] == vrefs
    with_cpl = D.draw_episode_dicts(dict(spec, cpl_share=0.5), PAPER, np.random.default_rng(3))
    assert with_cpl[0]["vin_v"] == eps[0]["vin_v"] and with_cpl != eps


@pytest.mark.parametrize(
    "bad",
    [
        {"cpl_share": 0.7, "pulsed_share": 0.5},
        {"cpl_share": -0.1},
        {"episodes": 0},
        {"vref_v": [120.0, 80.0]},
        {"lc_spread": 1.0},
        {"label_model": True},
        {"typo": 1},
        {"vref_v": [50.0, 55.0]},
    ],
)
def test_check_spec_rejects(bad):
    with pytest.raises(ConfigError):
        D.check_spec(dict(GENERAL, **bad) if "typo" not in bad else bad)


def test_batched_run_equals_one_episode_at_a_time():
    spec = dict(GENERAL, episodes=4, duration_s=0.02, stride=3)
    eps = D.draw_episodes(spec, PAPER, np.random.default_rng(3))
    mpc = make_expert(EXPERT)
    batched, _ = D.expert_rollouts(eps, mpc, PAPER, stride=3)
    singles = [D.expert_rollouts([sc], mpc, PAPER, stride=3, episode_offset=b)[0] for b, sc in enumerate(eps)]
    pd.testing.assert_frame_equal(batched, pd.concat(singles, ignore_index=True))
    assert list(batched.columns) == list(D.COLUMNS)
    assert sorted(batched["episode"].unique()) == [0, 1, 2, 3]
    assert np.allclose(batched["io_a"], batched["vc_v"] / batched["load_ohm"])
    assert np.allclose(batched["iff_a"], batched["vc_v"] * batched["io_a"] / batched["vin_v"])


def test_general_expert_regulates_at_the_corners_of_the_range():
    """conf/dataset/general.yaml's expert (K = 3 A/V, load feed-forward): start-up from (Vin, 0 A) at the
    corners of Vref x Vin x load x (L, C), true plant off the model by 20 %: within 0.5 % after 1 s,
    and no start-up overshoot above 0.5 % (K = 10 overshoots ~10 % at Vref 80 V / Vin 70 V / 20 W)."""
    from boostnet.metrics import run_metrics

    scs = []
    for vref, vin in ((80.0, 75.0), (120.0, 60.0), (100.0, 80.0)):
        for p in (20.0, 1500.0):
            for f in (0.8, 1.2):
                scs.append(
                    parse_scenario(
                        {
                            "name": f"c{vref:g}_{vin:g}_{p:g}_{f}",
                            "duration_s": 1.0,
                            "vref_v": [[0.0, vref]],
                            "load_ohm": [[0.0, vref**2 / p]],
                            "vin_v": [[0.0, vin]],
                            "plant": {"l_h": PAPER["l_h"] * f, "c_f": PAPER["c_f"] * (2.0 - f)},
                            "initial": {"vc_v": vin, "il_a": 0.0},
                        }
                    )
                )
    res = simulate(scs, make_expert(EXPERT), PAPER)
    for b, sc in enumerate(scs):
        m = {
            r["metric"]: r["value"]
            for r in run_metrics(res.t_s, res.vc_v[:, b], res.il_a[:, b], res.s[:, b], res.vref_v[:, b], [])
        }
        vref = sc.vref_v.value[0]
        assert abs(m["steady_state_error_v"]) <= 0.005 * vref, sc.name
        assert m["overshoot_pct"] <= 0.5, sc.name


def test_true_model_expert_equals_mpc_on_the_nominal_plant_and_differs_off_it():
    sc = load_scenario("paper_load_double", SCENARIO_DIR).truncated(0.05)
    mpc = make_expert(EXPERT)
    plain = simulate([sc], mpc, PAPER)
    wrapped = simulate([sc], D.labelling_expert(mpc, [sc], PAPER, "true_plant"), PAPER)
    assert np.array_equal(plain.decision, wrapped.decision)
    # on a mismatched plant the labeller predicts with the true L: a few decisions change
    raw = dict(sc.to_dict(), plant={"l_h": 0.008, "c_f": 0.12})
    sc2 = parse_scenario(raw)
    rate = D.label_disagreement([sc2], mpc, PAPER)
    assert 0.0 < rate < 0.1


# ---------------------------------------------------------------------------------------------
# dataset=paper: simulate's output unchanged
# ---------------------------------------------------------------------------------------------
def _old_samples(cfg) -> pd.DataFrame:
    """The pre-issue-9 simulate stage's samples, rebuilt from the library (its code, verbatim)."""
    from boostnet.pipeline.config import to_dict
    from boostnet.pipeline.paths import SCENARIO_DIR as SD

    model = to_dict(cfg.plant)
    sc = load_scenario(
        cfg.simulate.scenario, SD, ROOT, rng=np.random.default_rng(cfg.seed), default_vin_v=model["vin_v"]
    )
    if cfg.simulate.duration_s is not None:
        sc = sc.truncated(float(cfg.simulate.duration_s))
    res = simulate([sc], make_expert(to_dict(cfg.expert)), model, seed=cfg.seed)
    n = res.n_steps[0] + 1
    return pd.DataFrame(
        {
            "t_s": res.t_s[:n],
            "vref_v": res.vref_v[:n, 0],
            "vc_v": res.vc_meas_v[:n, 0],
            "il_a": res.il_meas_a[:n, 0],
            "s_opt": res.decision[:n, 0].astype(np.int64),
            "load_ohm": res.load_ohm[:n, 0],
            "vin_v": res.vin_v[:n, 0],
        }
    )


def test_dataset_paper_leaves_simulate_output_byte_identical(tmp_path):
    from boostnet.pipeline import simulate as stage

    base = make_cfg()
    ov = [
        f"paths.data_dir={tmp_path / 'new'}",
        "scale=ci",
        "simulate.duration_s=0.05",
        "simulate.progress=false",
    ]
    cfg = make_cfg(*ov, *([] if "dataset" in base else ["+dataset=paper"]))
    assert cfg.dataset.name == "paper"
    stage.run(cfg)
    artifact_io.write_parquet(_old_samples(cfg), tmp_path / "old.parquet")
    new = (tmp_path / "new" / "simulate" / "samples.parquet").read_bytes()
    assert new == (tmp_path / "old.parquet").read_bytes()
    # without the dataset group (conf/config.yaml before issue 9) the bytes are the same too
    if "dataset" not in base:
        stage.run(make_cfg(f"paths.data_dir={tmp_path / 'nogroup'}", *ov[1:]))
        assert (tmp_path / "nogroup" / "simulate" / "samples.parquet").read_bytes() == new


# ---------------------------------------------------------------------------------------------
# one tiny DAgger round, end to end through the stages
# ---------------------------------------------------------------------------------------------
def test_one_tiny_dagger_round_end_to_end(tmp_path):
    from boostnet.pipeline import dagger as dstage
    from boostnet.pipeline import simulate as sstage
    from boostnet.pipeline import split as pstage

    held = tmp_path / "held.yaml"
    held.write_text(
        "name: tiny_heldout\nduration_s: 0.03\nvref_v: [[0.0, 100.0]]\n"
        "load_ohm: [[0.0, 20.0], [0.015, 10.0]]\nvin_v: [[0.0, 70.0]]\nplant: {l_h: 0.012}\n"
        "initial: {vc_v: 99.0, il_a: 8.0}\n"
    )
    cfg = cfg_with(
        "dataset=general",
        f"paths.data_dir={tmp_path}",
        "simulate.progress=false",
        "dataset.episodes=4",
        "dataset.duration_s=0.03",
        "dataset.stride=2",
        "dagger.rounds=1",
        "dagger.episodes=2",
        "dagger.eval_episodes=2",
        "dagger.replicates=1",
        "dagger.eval_overrides={duration_s: 0.03, vref_levels: 1, load_levels: 2}",
        "dagger.hidden=3",
        "dagger.epochs=5",
        "dagger.n_jobs=1",
        "dagger.progress=false",
        "dagger.ablation=[[vref_v,vc_v,il_a],[vref_v,vc_v,il_a,vin_v,io_a]]",
        f"dagger.heldout=[{held}]",
        "dagger.baseline_network=null",
    )
    meta = sstage.run(cfg)
    samples = pd.read_parquet(tmp_path / "simulate" / "samples.parquet")
    assert list(samples.columns) == list(D.COLUMNS) and len(samples) == meta["rows"] == 4 * 301
    pstage.run(cfg)
    dmeta = dstage.run(cfg)
    out = tmp_path / "dagger"
    r = pd.read_parquet(out / "rounds.parquet")
    assert set(r["method"]) == {"dagger", "bc"} and sorted(r["round"].unique()) == [0, 1]
    for k in (
        "labels",
        "val_accuracy",
        "test_accuracy",
        "mpc_agreement",
        "cl_ss_err_mean_pct",
        "cl_match_share",
    ):
        assert k in r.columns
    lab = r.set_index(["method", "round"])["labels"]
    assert lab[("dagger", 1)] == lab[("bc", 1)] > lab[("dagger", 0)] == lab[("bc", 0)]
    assert r["mpc_agreement"].between(0, 1).all()
    labels = pd.read_parquet(out / "labels.parquet")
    assert labels.groupby("method").size()["dagger"] == labels.groupby("method").size()["bc"]
    for m in ("dagger", "bc"):
        arrays, nmeta = network.load_network(out / m, stage="dagger")
        assert nmeta["features"] == list(cfg.features) and nmeta["round"] == 1
        ANNController(arrays, nmeta["features"])  # usable in closed loop
        assert (out / m / "round_0" / "weights.npz").is_file()
    held_m = pd.read_parquet(out / "heldout_metrics.parquet")
    assert set(held_m["controller"]) == {"mpc", "dagger", "bc"} and set(held_m["scenario"]) == {
        "tiny_heldout"
    }
    assert len(pd.read_parquet(out / "ablation.parquet")) == 2
    assert dmeta["heldout_verdicts"] and "outputs" in dmeta
    # the report section renders from these artifacts
    from boostnet.report.general import general_blocks
    from boostnet.report.render import Fig, to_markdown

    class Art:
        data_dir = tmp_path

    blocks = general_blocks(Art(), {"dpi": 40})
    assert any(isinstance(b, Fig) for b in blocks)
    md = to_markdown([b for b in blocks if not isinstance(b, Fig)], "t")
    assert "DAgger" in md and "tiny_heldout" in md


def test_dagger_refuses_paper_data(tmp_path):
    from boostnet.pipeline import dagger as dstage

    base = make_cfg()
    cfg = make_cfg(f"paths.data_dir={tmp_path}", *([] if "dagger" in base else ["+dagger=default"]))
    with pytest.raises(ConfigError, match="dataset.name"):
        dstage.run(cfg)


def test_closed_loop_features_equal_the_dataset_columns():
    """What ANNController measures in closed loop is what the network was trained on, column by column."""
    from boostnet.controllers.ann import FEATURES
    from boostnet.controllers.base import ControlContext

    spec = dict(GENERAL, episodes=3, duration_s=0.01, stride=5)
    eps = D.draw_episodes(spec, PAPER, np.random.default_rng(7))
    df, _ = D.expert_rollouts(eps, make_expert(EXPERT), PAPER, stride=5)
    g = 1.0 / df["load_ohm"].to_numpy()
    ctx = ControlContext(t_s=1.0 / PAPER["fs_hz"], model=None, maps=None, g_s=g, vin_v=df["vin_v"].to_numpy())
    v, i, vref = df["vc_v"].to_numpy(), df["il_a"].to_numpy(), df["vref_v"].to_numpy()
    assert set(FEATURES) <= set(df.columns)
    for name, f in FEATURES.items():
        np.testing.assert_allclose(f(v, i, vref, ctx), df[name].to_numpy(), rtol=1e-12, err_msg=name)


def test_episode_kinds_are_counted_and_reported():
    from boostnet.report.general import _kinds

    spec = dict(GENERAL, episodes=40)
    eps = D.draw_episodes(spec, PAPER, np.random.default_rng(5))
    kinds = [D.episode_kind(e) for e in eps]
    assert set(kinds) == {"resistor", "cpl", "pulsed"}
    table = D.episodes_table(eps, PAPER)
    for k, e, top in zip(kinds, eps, table["constant_power_max_w"]):
        assert (top > 0) == (k != "resistor") and (top == 0 or top == max(e.load_w.value))
    counts = {k: kinds.count(k) for k in ("resistor", "cpl", "pulsed")}
    text = _kinds({"episode_kinds": counts, "episode_ranges": {"constant_power_max_w": [0.0, 1234.4]}})
    assert f"{counts['cpl']} episodes draw them as constant-power loads" in text and "1234 W" in text
    assert _kinds({"episode_kinds": {"resistor": 64, "cpl": 0, "pulsed": 0}}) == ""


_EVAL = {
    "band": 0.02,
    "steady_window_s": 0.01,
    "scenarios": ["heldout_vref85"],
    "controllers": ["mpc", "dagger"],
}


def _dagger_data(tmp_path, old_style=False):
    import json

    from boostnet.pipeline import lineage

    from .test_lineage import _cfg, _commit

    d = tmp_path / "data"
    _commit(_cfg(d, evaluate=dict(_EVAL)), "dagger", {"rounds.parquet": b"R"})
    if old_style:  # a meta written before: the evaluate section recorded whole
        p = d / "dagger" / "meta.json"
        meta = json.loads(p.read_text())
        meta["config_read"]["evaluate"] = dict(_EVAL)
        meta["meta_sha256"] = lineage.meta_digest(meta)
        artifact_io.write_json(meta, p)
    return d


@pytest.mark.parametrize("old_style", [False, True], ids=["new meta", "meta recorded whole"])
def test_evaluating_the_dagger_network_on_a_user_scenario_with_some_controllers_needs_no_rerun(
    tmp_path, old_style
):
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline.lineage import Inputs, stage_config

    from .test_lineage import _cfg

    d = _dagger_data(tmp_path, old_style)
    mine = dict(_EVAL, scenarios=[str(tmp_path / "my_scenario.yaml")], controllers=["dagger"])
    reader = Inputs(d, "evaluate", stage_config(_cfg(d, evaluate=mine), "evaluate"))
    assert reader.read("dagger/rounds.parquet", "dagger") == b"R"
    # a key DAgger's networks do depend on is still refused
    other = Inputs(d, "evaluate", stage_config(_cfg(d, evaluate=dict(mine, band=0.05)), "evaluate"))
    with pytest.raises(MissingArtifactError, match="evaluate.band"):
        other.read("dagger/rounds.parquet", "dagger")


def test_the_dagger_meta_records_only_the_evaluate_keys_it_depends_on(tmp_path):
    import json

    d = _dagger_data(tmp_path)
    made = json.loads((d / "dagger" / "meta.json").read_text())["config_read"]
    assert made["evaluate"] == {"band": 0.02, "steady_window_s": 0.01}


def test_the_general_network_evaluated_on_a_user_scenario_with_some_controllers_end_to_end(tmp_path):
    """A tiny DAgger round, then the evaluate stage on the user's own scenario file with a subset of
    the controllers: no re-run of dagger asked for; a changed evaluate.band still is."""
    import pandas as pd

    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline import dagger as dstage
    from boostnet.pipeline import evaluate as estage
    from boostnet.pipeline import simulate as sstage
    from boostnet.pipeline import split as pstage

    held = tmp_path / "held.yaml"
    held.write_text(
        "name: tiny_heldout\nduration_s: 0.03\nvref_v: [[0.0, 100.0]]\nload_ohm: [[0.0, 20.0]]\nvin_v: [[0.0, 70.0]]\n"
    )
    mine = tmp_path / "my_scenario.yaml"
    mine.write_text("name: my_scenario\nduration_s: 0.02\nvref_v: [[0.0, 90.0]]\nload_ohm: [[0.0, 30.0]]\n")
    base = [
        "dataset=general",
        f"paths.data_dir={tmp_path / 'data'}",
        f"paths.reports_dir={tmp_path / 'reports'}",
        "simulate.progress=false",
        "dataset.episodes=2",
        "dataset.duration_s=0.02",
        "dataset.stride=4",
        "dagger.rounds=0",
        "dagger.episodes=1",
        "dagger.eval_episodes=1",
        "dagger.replicates=1",
        "dagger.eval_overrides={duration_s: 0.02, vref_levels: 1, load_levels: 1}",
        "dagger.hidden=2",
        "dagger.epochs=2",
        "dagger.n_jobs=1",
        "dagger.progress=false",
        "dagger.ablation=[]",
        f"dagger.heldout=[{held}]",
        "dagger.baseline_network=null",
        "evaluate.progress=false",
        "evaluate.literal_check=false",
    ]
    cfg = cfg_with(*base)
    for stage in (sstage, pstage, dstage):
        stage.run(cfg)
    estage.run(cfg_with(*base, f"evaluate.scenarios=[{mine}]", "evaluate.controllers=[mpc,ann_br]"))
    m = pd.read_parquet(tmp_path / "data" / "evaluate" / "metrics.parquet")
    assert set(m["scenario"]) == {"my_scenario"} and set(m["controller"]) == {"mpc", "ann_br"}
    with pytest.raises(MissingArtifactError, match="evaluate.band"):
        estage.run(cfg_with(*base, f"evaluate.scenarios=[{mine}]", "evaluate.band=0.05"))
