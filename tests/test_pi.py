"""PI controllers: the paper's gains as printed (measured behaviour) and the tuned cascade.

Measured numbers (exact simulator, paper plant L = 10 mH, rL = 80 mOhm, 20 kHz, Vin 70 V):

pi_paper (kp 0.054, ki 8.86, single-loop duty PI), 100 mF: peak 235.4 V at 0.213 s (609 A) on all
three paper scenarios, never settles in the 2 % band; at 0.8 s 175.5 / 167.0 / 151.1 V
(normal / load_disconnect / load_double). 100 uF: relaxation oscillation ~11 V <-> 750-996 V,
never settles, not flagged as diverged (< 1e4 V).

pi_tuned (shipped gains, 100 mF): start-up settles (2 % band) at 87.35 ms with 1.07 % overshoot,
40.0 A peak current; load steps stay inside the band (0.17 % overshoot on disconnect, 0.18 %
undershoot on 20 -> 10 ohm); steady-state error < 1e-6 V except the open-circuit segment
(+0.16 V: nothing can discharge the output).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from boostnet import tuning
from boostnet.controllers.base import ControlContext
from boostnet.controllers.pi import PICascade, PIPaper
from boostnet.errors import ConfigError
from boostnet.metrics import run_metrics
from boostnet.pipeline import tune
from boostnet.plant import ModeMaps, PlantParams
from boostnet.scenario import load_scenario, parse_scenario
from boostnet.simulation import simulate

from .conftest import PAPER, PAPER_100UF, ROOT, SCENARIO_DIR

NAMES = ("paper_normal", "paper_load_disconnect", "paper_load_double")
CONTROLLERS_YAML = ROOT / "conf" / "controllers" / "default.yaml"


def shipped() -> dict:
    return yaml.safe_load(CONTROLLERS_YAML.read_text())


def tuned_controller() -> PICascade:
    return PICascade(**shipped()["pi_tuned"])


@pytest.fixture(scope="module")
def paper_scenarios():
    return [load_scenario(n, SCENARIO_DIR) for n in NAMES]


def seg_metrics(res, b) -> dict:
    """{(segment, metric): value} of column b, with boostnet.metrics."""
    sc = res.scenarios[b]
    n = res.n_steps[b] + 1
    rows = run_metrics(
        res.t_s[:n],
        res.vc_v[:n, b],
        res.il_a[:n, b],
        res.s[:n, b],
        res.vref_v[:n, b],
        sc.event_times(),
        pwm=True,
    )
    return {(r["segment"], r["metric"]): r["value"] for r in rows}


def n_segments(m: dict) -> int:
    return 1 + max(seg for seg, _ in m)


def short(name="short", duration=0.15, loads=((0.0, 20.0), (0.1, 10.0)), **kw):
    return parse_scenario(
        dict(
            name=name,
            duration_s=duration,
            vref_v=[[0.0, 95.0]],
            load_ohm=[list(p) for p in loads],
            vin_v=[[0.0, 70.0]],
            **kw,
        )
    )


def make_ctx(batch: int, model=PAPER) -> ControlContext:
    p = PlantParams.broadcast(batch, model["l_h"], model["c_f"], model["rl_ohm"])
    g = np.full(batch, 1.0 / 20.0)
    t_s = 1.0 / model["fs_hz"]
    return ControlContext(t_s=t_s, model=p, maps=ModeMaps.build(p, g, t_s), g_s=g, vin_v=np.full(batch, 70.0))


# ---------------------------------------------------------------------------
# config
# ---------------------------------------------------------------------------


def test_config_file_keys_and_construction():
    cfg = shipped()
    assert set(cfg) == {"pi_paper", "pi_tuned", "fixed_duty"}
    assert cfg["pi_paper"] == {"kp": 0.054, "ki": 8.86, "d_max": 0.95}
    assert set(cfg["pi_tuned"]) == {"kp_v", "ki_v", "kp_i", "ki_i", "i_max_a", "d_max"}
    assert cfg["pi_tuned"]["i_max_a"] == 40.0  # the MPC's current limit: a fair comparison
    assert "python -m boostnet.pipeline.tune" in CONTROLLERS_YAML.read_text()
    p = PIPaper(**cfg["pi_paper"])
    assert (p.name, p.pwm, p.kp, p.ki) == ("pi_paper", True, 0.054, 8.86)
    c = PICascade(**cfg["pi_tuned"])
    assert (c.name, c.pwm) == ("pi_tuned", True)


def test_bad_gains_raise_config_error():
    with pytest.raises(ConfigError, match="kp_v"):
        PICascade(kp_v=-1.0, ki_v=1.0, kp_i=1.0, ki_i=1.0)
    with pytest.raises(ConfigError, match="d_max"):
        PIPaper(d_max=1.5)
    with pytest.raises(ConfigError, match="ki"):
        PIPaper(ki=float("nan"))
    c = PICascade(kp_v=np.ones(3), ki_v=1.0, kp_i=1.0, ki_i=1.0)
    with pytest.raises(ConfigError, match=r"shape \(2,\)"):
        c.reset(make_ctx(2))


# ---------------------------------------------------------------------------
# pi_tuned with the shipped gains on the paper scenarios (100 mF)
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tuned_runs(paper_scenarios):
    return simulate(paper_scenarios, tuned_controller(), PAPER, on_diverge="record")


@pytest.mark.parametrize("b", range(len(NAMES)), ids=NAMES)
def test_pi_tuned_regulates_paper_scenarios(tuned_runs, b):
    res = tuned_runs
    m = seg_metrics(res, b)
    assert not res.diverged[b]
    # start-up: current-limited (40 A) like the MPC (86 ms), then inside the band with < 5 % overshoot
    assert 0.08 < m[(0, "settling_time_s")] < 0.095  # measured 87.35 ms
    assert m[(0, "overshoot_pct")] < 2.0  # measured 1.07 %
    assert m[(0, "peak_il_a")] < 41.0  # the current limit holds (40.0 A)
    for seg in range(n_segments(m)):
        assert np.isfinite(m[(seg, "settling_time_s")]), f"segment {seg} never settles"
        assert m[(seg, "overshoot_pct")] < 5.0
        assert m[(seg, "undershoot_pct")] < 2.0
    sc = res.scenarios[b]
    for seg in range(n_segments(m)):
        sse = abs(m[(seg, "steady_state_error_v")])
        if seg > 0 and np.isinf(sc.load_ohm.at(sc.event_times()[seg - 1])):
            assert sse < 0.5  # open circuit: the output cannot be discharged (measured +0.16 V)
        else:
            assert sse < 1e-3
    assert abs(res.vc_v[res.n_steps[b], b] - 95.0) < 0.2


def test_pi_tuned_load_steps_stay_in_band(tuned_runs):
    m = seg_metrics(tuned_runs, NAMES.index("paper_load_double"))
    assert m[(1, "settling_time_s")] == 0.0  # never leaves the 2 % band after 20 -> 10 ohm
    assert m[(1, "undershoot_pct")] < 0.5  # measured 0.18 %


# ---------------------------------------------------------------------------
# tuning
# ---------------------------------------------------------------------------


def test_shipped_gains_equal_full_tuning():
    """The full procedure (python -m boostnet.pipeline.tune, seed 0; ~15 s) reproduces the shipped gains."""
    res = tuning.tune_cascade(PAPER, list(NAMES), seed=0, verify=False, scenario_dir=SCENARIO_DIR)
    cfg = shipped()["pi_tuned"]
    for k in tuning.GAINS:
        assert res[k] == cfg[k], k
    assert res["cost"] < res["cost_start"]  # 0.503 vs 1.0 (analytic start)
    assert res["phase_margin_deg"] >= 44.0  # on the 45 deg margin bound
    assert res["n_evaluated"] == 512
    assert tune.config_block(res) == CONTROLLERS_YAML.read_text()


def test_tuning_reduced_budget_is_deterministic_and_improves():
    kw = {
        "n_candidates": (12, 6),
        "spans_dec": (1.0, 0.3),
        "startup_s": 0.12,
        "tail_s": 0.08,
        "verify": False,
        "scenario_dir": SCENARIO_DIR,
    }
    scs = ["paper_load_double"]
    a = tuning.tune_cascade(PAPER, scs, seed=3, **kw)
    b = tuning.tune_cascade(PAPER, scs, seed=3, **kw)
    c = tuning.tune_cascade(PAPER, scs, seed=4, **kw)

    def gains(r):
        return tuple(r[k] for k in tuning.GAINS)

    assert gains(a) == gains(b) and a["cost"] == b["cost"] and a["history"] == b["history"]
    assert gains(a) != gains(c)
    assert a["cost"] < a["cost_start"] and c["cost"] < c["cost_start"]
    assert all(x >= y for x, y in zip(a["history"], a["history"][1:]))


def test_tuning_window_keeps_events_and_shortens_gaps():
    sc = load_scenario("paper_load_disconnect", SCENARIO_DIR)
    w = tuning.tuning_window(sc, startup_s=0.2, gap_s=0.1, tail_s=0.15)
    assert w.event_times() == [0.2, 0.3, 0.4]
    assert w.load_ohm.value == sc.load_ohm.value
    assert w.duration_s == pytest.approx(0.55)
    assert tuning.tuning_window(load_scenario("paper_normal", SCENARIO_DIR)).duration_s == 0.2


def test_meter_cost_terms_match_metrics_of_recorded_traces():
    """The streamed cost terms equal boostnet.metrics (and the ITAE formula) on full traces."""
    scs = [
        short(duration=0.12, loads=((0.0, 20.0), (0.09, 10.0))),
        short(name="open", duration=0.12, loads=((0.0, 20.0), (0.1, float("inf")))),
    ]
    gains = {
        "kp_v": np.array([31.25, 5.0, 200.0]),
        "ki_v": np.array([2631.0, 10.0, 3e4]),
        "kp_i": np.array([1.0, 0.3, 1.0]),
        "ki_i": np.array([390.8, 100.0, 1000.0]),
    }
    evals = tuning.evaluate_gains(gains, scs, PAPER)
    for sc, ev in zip(scs, evals):
        res = simulate([sc] * 3, PICascade(**gains), PAPER, on_diverge="record")
        for j in range(3):
            m = seg_metrics(res, j)
            t, e = res.t_s, res.vc_v[:, j] - res.vref_v[:, j]
            starts = [0, *(round(te / 50e-6) for te in sc.event_times()), t.size]
            for seg in range(n_segments(m)):
                a, z = starts[seg], starts[seg + 1]
                itae = np.sum((t[a:z] - t[a]) * np.abs(e[a:z])) * 50e-6
                assert ev["itae"][seg, j] == pytest.approx(itae, rel=1e-9, abs=1e-15)
                # the tuner's cost term is the peak above the reference (boostnet.metrics measures
                # overshoot in the step's direction since issue 28: the same wherever the segment
                # is not a downward step)
                above = 100.0 * max(0.0, float(np.max(e[a:z]))) / abs(res.vref_v[z - 1, j])
                assert ev["overshoot_pct"][seg, j] == pytest.approx(above, rel=1e-9, abs=1e-12)
                if not res.vc_v[a, j] >= 1.01 * res.vref_v[z - 1, j]:
                    assert above == pytest.approx(m[(seg, "overshoot_pct")], rel=1e-9, abs=1e-12)
                assert ev["settled"][seg, j] == np.isfinite(m[(seg, "settling_time_s")])


def test_phase_margin_of_analytic_start_and_shipped_gains(paper_scenarios):
    start = tuning.analytic_design(PAPER, paper_scenarios)
    assert start["kp_v"] == pytest.approx(14.74, rel=1e-3)
    assert start["kp_i"] == pytest.approx(0.6614, rel=1e-3)
    pm = tuning.outer_phase_margin_deg(start, PAPER, paper_scenarios)
    assert 60.0 < pm[0] < 90.0  # 73.5 deg
    pm_shipped = tuning.outer_phase_margin_deg(shipped()["pi_tuned"], PAPER, paper_scenarios)
    assert 44.0 < pm_shipped[0] < 50.0  # 45.2 deg: the margin bound is active
    assert shipped()["pi_tuned"]["kp_i"] <= tuning.kp_i_limit(PAPER, paper_scenarios)


# ---------------------------------------------------------------------------
# pi_paper: the paper's gains as a plain duty PI (documented behaviour)
# ---------------------------------------------------------------------------


def test_pi_paper_100mF_overshoots_to_235V_and_never_settles(paper_scenarios):
    res = simulate(paper_scenarios, PIPaper(), PAPER, on_diverge="record")
    finals = []
    for b in range(len(NAMES)):
        n = res.n_steps[b]
        v = res.vc_v[: n + 1, b]
        m = seg_metrics(res, b)
        assert not res.diverged[b]
        assert 230.0 < v.max() < 240.0  # 235.4 V
        assert 0.19 < res.t_s[np.argmax(v)] < 0.23  # at 0.213 s
        assert m[(0, "peak_il_a")] > 500.0  # 609 A: no current limit
        assert all(np.isnan(m[(s, "settling_time_s")]) for s in range(n_segments(m)))
        finals.append(v[-1])
    np.testing.assert_allclose(finals, [175.5, 167.0, 151.1], atol=0.5)


def test_pi_paper_100uF_oscillates_by_hundreds_of_volts(paper_scenarios):
    res = simulate(paper_scenarios, PIPaper(), PAPER_100UF, on_diverge="record")
    for b in range(len(NAMES)):
        n = res.n_steps[b]
        tail = res.vc_v[n + 1 - 4000 : n + 1, b]  # last 0.2 s
        m = seg_metrics(res, b)
        assert not res.diverged[b]
        assert tail.max() > 700.0 and tail.min() < 30.0  # ~11-28 V <-> 750-996 V
        assert all(np.isnan(m[(s, "settling_time_s")]) for s in range(n_segments(m)))


def test_pi_paper_diverging_run_is_recorded_not_raised():
    # A gain large enough to leave the valid range on 100 uF: recorded as diverged, no exception.
    sc = short(duration=0.1, loads=((0.0, 20.0),))
    res = simulate(
        [sc, sc],
        PIPaper(kp=[0.054, 0.054], ki=[8.86, 8.86]),
        PAPER_100UF,
        on_diverge="record",
        diverge_v=500.0,
    )
    assert res.diverged.all() and np.all(np.isfinite(res.diverged_at_s))


# ---------------------------------------------------------------------------
# anti-windup
# ---------------------------------------------------------------------------


def test_pi_paper_integrator_frozen_while_saturated():
    ctx = make_ctx(2)
    c = PIPaper()
    c.reset(ctx)
    vref = np.full(2, 95.0)
    for _ in range(2000):  # 0.1 s at +25 V error: the duty saturates at d_max
        d = c.decide(np.full(2, 70.0), np.zeros(2), vref, ctx)
        assert np.all(d == 0.95)
    assert np.all(c.x == 0.0)  # unclamped it would hold 25 V * 0.1 s = 2.5 V s
    # Unwinding direction still integrates: saturated high but a negative error.
    c.x[:] = 1.0
    c.decide(np.full(2, 96.0), np.zeros(2), vref, ctx)
    assert np.all(c.x == pytest.approx(1.0 - 50e-6))
    # Saturated low with a negative error: frozen again.
    c.x[:] = 0.0
    c.decide(np.full(2, 120.0), np.zeros(2), vref, ctx)
    assert np.all(c.x == 0.0)
    # Linear range: plain integration.
    c.decide(np.full(2, 94.0), np.zeros(2), vref, ctx)
    assert np.all(c.x == pytest.approx(50e-6))


class _Spy(PICascade):
    def reset(self, ctx):
        super().reset(ctx)
        self.log = []

    def decide(self, vc_v, il_a, vref_v, ctx):
        xv, xi = self.x_v.copy(), self.x_i.copy()
        d = super().decide(vc_v, il_a, vref_v, ctx)
        self.log.append((vc_v.copy(), vref_v.copy(), xv, self.x_v.copy(), xi, self.x_i.copy(), d.copy()))
        return d


def test_pi_cascade_integrators_bounded_during_current_limited_startup():
    cfg = shipped()["pi_tuned"]
    spy = _Spy(**cfg)
    res = simulate([short(duration=0.15, loads=((0.0, 20.0),))], spy, PAPER)
    v, vref, xv0, xv1, _, xi1, d = (np.array([row[j][0] for row in spy.log]) for j in range(7))
    e = vref - v
    u_v = cfg["kp_v"] * e + cfg["ki_v"] * xv0
    saturated = (u_v > cfg["i_max_a"]) & (e > 0)
    assert saturated.sum() > 1000  # the start-up is current-limited for > 50 ms
    np.testing.assert_array_equal(xv1[saturated], xv0[saturated])
    # Bounded: the integral part of the current reference never exceeds the current limit,
    # although the error integral over the start-up is ~1.4 V s (x ki_v = 3700 A unclamped).
    assert np.sum(np.clip(e, 0, None)) * 50e-6 * cfg["ki_v"] > 10 * cfg["i_max_a"]
    assert np.max(np.abs(cfg["ki_v"] * xv1)) < cfg["i_max_a"]
    assert np.max(np.abs(cfg["ki_i"] * xi1)) < cfg["d_max"]
    assert np.all((d >= 0.0) & (d <= cfg["d_max"]))
    assert res.il_a.max() < 41.0


# ---------------------------------------------------------------------------
# batch == one by one
# ---------------------------------------------------------------------------


def _assert_same(batch_res, singles):
    for b, r in enumerate(singles):
        n = r.n_steps[0] + 1
        for name in ("vc_v", "il_a", "s"):
            np.testing.assert_allclose(
                getattr(batch_res, name)[:n, b],
                getattr(r, name)[:, 0],
                rtol=1e-12,
                atol=1e-9,
                err_msg=f"column {b} {name}",
            )


def test_pi_cascade_batch_of_gain_sets_equals_one_by_one():
    scs = [short(), short(name="open", loads=((0.0, 20.0), (0.1, float("inf")))), short(duration=0.12)]
    gains = {
        "kp_v": np.array([31.25, 5.0, 80.0]),
        "ki_v": np.array([2631.0, 20.0, 9000.0]),
        "kp_i": np.array([1.0, 0.2, 1.5]),
        "ki_i": np.array([390.8, 50.0, 2000.0]),
    }
    batch = simulate(scs, PICascade(**gains), PAPER, on_diverge="record")
    singles = [
        simulate([sc], PICascade(**{k: float(g[j]) for k, g in gains.items()}), PAPER, on_diverge="record")
        for j, sc in enumerate(scs)
    ]
    _assert_same(batch, singles)


def test_pi_paper_batch_equals_one_by_one():
    scs = [
        short(duration=0.08, loads=((0.0, 20.0), (0.05, 10.0))),
        short(name="open", duration=0.1, loads=((0.0, 20.0), (0.05, float("inf")))),
    ]
    for model in (PAPER, PAPER_100UF):
        batch = simulate(scs, PIPaper(), model, on_diverge="record")
        singles = [simulate([sc], PIPaper(), model, on_diverge="record") for sc in scs]
        _assert_same(batch, singles)
