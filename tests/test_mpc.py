"""The expert MPC on the paper's scenarios, and its documented failure with the literal cost."""

from pathlib import Path

import numpy as np
import pytest

from boostnet.controllers import MPC
from boostnet.errors import ConfigError
from boostnet.metrics import run_metrics
from boostnet.scenario import load_scenario, parse_scenario
from boostnet.simulation import simulate

from .conftest import PAPER, SCENARIO_DIR


@pytest.fixture(scope="module")
def paper_runs():
    names = ["paper_normal", "paper_load_disconnect", "paper_load_double"]
    scs = [load_scenario(n, SCENARIO_DIR) for n in names]
    return scs, simulate(scs, MPC(), PAPER)


def metrics_of(res, b):
    sc = res.scenarios[b]
    rows = run_metrics(
        res.t_s, res.vc_v[:, b], res.il_a[:, b], res.s[:, b], res.vref_v[:, b], sc.event_times()
    )
    return {(r["segment"], r["metric"]): r["value"] for r in rows}


def test_paper_literal_never_boosts():
    sc = load_scenario("paper_normal", SCENARIO_DIR)
    res = simulate([sc], MPC(cost="paper_literal"), PAPER)
    v = res.vc_v[:, 0]
    assert np.all(res.s[:, 0] == 0)  # the switch is never turned on
    assert np.mean(v[-2000:]) < 70.0  # settles below Vin (69.7 V: rL drop)
    assert np.max(v) < 71.0  # only the input LC ringing, never a boost
    assert np.max(v) < 0.8 * 95.0


def test_mpc_regulates_paper_normal(paper_runs):
    scs, res = paper_runs
    m = metrics_of(res, 0)
    assert abs(m[(0, "steady_state_error_v")]) <= 0.1
    assert m[(0, "settling_time_s")] <= 0.100
    # docs/paper-notes.md section 3: ~86 ms to the 2 % band with the 40 A current limit.
    assert 0.080 <= m[(0, "settling_time_s")] <= 0.092


def test_mpc_holds_load_disconnect_within_1v(paper_runs):
    scs, res = paper_runs
    t, v = res.t_s, res.vc_v[:, 1]
    m = metrics_of(res, 1)
    # Start-up (segment 0) counts from the first time the output comes within 1 V.
    reached = t >= t[np.argmax(v >= 94.0)]
    assert np.max(np.abs(v[reached] - 95.0)) <= 1.0
    for seg in (1, 2, 3):  # each load event: no overshoot or undershoot beyond 1 V
        assert m[(seg, "overshoot_pct")] * 0.95 <= 1.0 and m[(seg, "undershoot_pct")] * 0.95 <= 1.0
    # Measured in docs/paper-notes.md: 95.63 V with no load; 94.36 V at 10 ohm (K = 10, no feed-forward).
    assert 95.5 < np.max(v[(t > 0.4) & (t < 0.5)]) < 95.7
    assert 94.3 < np.mean(v[t > 0.75]) < 94.45


def test_mpc_load_feedforward_removes_droop():
    sc = load_scenario("paper_load_double", SCENARIO_DIR)
    res = simulate([sc], MPC(load_feedforward=True), PAPER)
    assert abs(np.mean(res.vc_v[-1000:, 0]) - 95.0) < 0.05


def test_enumeration_horizon_one_equals_fast_path():
    rng = np.random.default_rng(1)
    sc = parse_scenario(dict(name="r", duration_s=0.02, vref_v=[[0, 95.0]], load_ohm=[[0, 20.0]]))
    from boostnet.controllers.base import ControlContext
    from boostnet.plant import ModeMaps, PlantParams

    b = 2000
    p = PlantParams.broadcast(b, 10e-3, 0.1, 0.08)
    g = rng.uniform(0, 0.2, b)
    ctx = ControlContext(t_s=50e-6, model=p, maps=ModeMaps.build(p, g, 50e-6), g_s=g, vin_v=np.full(b, 70.0))
    # a third of the states at zero current or at the diode's edge: blocked and DCM periods
    v, i, vref = rng.uniform(60, 110, b), rng.uniform(0, 40, b), np.full(b, 95.0)
    i = np.where(rng.random(b) < 0.2, 0.0, np.where(rng.random(b) < 0.15, rng.uniform(0, 0.05, b), i))
    for cost in ("current_reference", "paper_literal"):
        fast = MPC(cost=cost).decide(v, i, vref, ctx)
        enum = MPC(cost=cost)._enumerate(v, i, vref, ctx)
        np.testing.assert_array_equal(fast, enum)
        # N = 1's costs without the diode's zero search: the full successors' costs, bit for bit
        staged = np.column_stack(MPC(cost=cost)._stage(i, v, vref, ctx)[4:])
        np.testing.assert_array_equal(MPC(cost=cost).first_move_costs(v, i, vref, ctx), staged)
    assert sc.n_steps(50e-6) == 400


@pytest.mark.parametrize("horizon", [2, 4])
def test_longer_horizons_regulate(horizon):
    sc = parse_scenario(dict(name="h", duration_s=0.2, vref_v=[[0, 95.0]], load_ohm=[[0, 20.0]]))
    res = simulate([sc], MPC(horizon=horizon), PAPER)
    assert abs(np.mean(res.vc_v[-1000:, 0]) - 95.0) < 0.2


@pytest.mark.parametrize("kwargs", [dict(horizon=0), dict(horizon=11), dict(cost="energy"), dict(i_max_a=0)])
def test_bad_expert_settings(kwargs):
    """The MPC names its own parameter; the pipeline adds the section (expert.<key>)."""
    from boostnet.errors import within

    key = next(iter(kwargs))
    with pytest.raises(ConfigError, match=f"^{key}="):
        MPC(**kwargs)
    with pytest.raises(ConfigError, match=f"^expert\\.{key}="), within("expert"):
        MPC(**kwargs)


def test_the_100uF_expert_regulates_its_20_ohm_segments():
    """conf/expert/mpc_100uF.yaml on plant=paper_100uF (issue 28, item 10): the 20 ohm segments
    regulate with the scheme's ~3 V ripple (i T / C = 3.5 V at 7 A); the open circuit cannot."""
    import yaml

    from boostnet.controllers import MPC
    from boostnet.scenario import load_scenario
    from boostnet.simulation import simulate

    root = Path(__file__).resolve().parents[1]
    cfg = yaml.safe_load((root / "conf" / "expert" / "mpc_100uF.yaml").read_text())
    plant = yaml.safe_load((root / "conf" / "plant" / "paper_100uF.yaml").read_text())
    plant.pop("name")
    ctrl = MPC(
        **{k: cfg[k] for k in ("horizon", "cost", "k_a_per_v", "i_bias_a", "i_max_a", "load_feedforward")}
    )
    sc = load_scenario("paper_load_disconnect", root / "conf" / "scenario")
    m = simulate([sc], ctrl, plant, on_diverge="record").metrics()
    get = m.set_index(["segment", "metric"])["value"]
    assert [get[(g, "regulates")] for g in range(4)] == [1.0, 0.0, 1.0, 0.0]
    assert 2.5 < get[(0, "ripple_pp_v")] < 3.5 and abs(get[(0, "steady_state_error_v")]) < 0.5
    assert get[(1, "steady_state_error_v")] > 118.0 - 95.0  # 1/2 L i^2 at 7 A lifts 100 uF to >= 118 V
    assert get[(0, "limit_cycle")] == 0.0 and get[(0, "settling_time_s")] < 0.02


def test_make_expert_passes_every_key_its_class_takes_and_refuses_unknown_ones():
    from boostnet.controllers import LONG_KEYS, LongHorizonMPC, make_expert
    from boostnet.errors import ConfigError

    long = make_expert({"name": "x", "cost": "voltage", "horizon": 4, "blocking": [1, 2], "w_sw": 0.25})
    assert isinstance(long, LongHorizonMPC) and long.w_sw == 0.25 and long.blocking == [1, 2]
    assert "weight_by_length" in LONG_KEYS  # from the constructor, not a hand-kept list
    # the other expert's keys are passed over (evaluate's literal check reuses the long section)
    assert make_expert({"cost": "current_reference", "horizon": 2, "blocking": [1, 2]}).horizon == 2
    with pytest.raises(ConfigError, match=r"expert\.w_vv"):
        make_expert({"cost": "voltage", "w_vv": 1.0})
