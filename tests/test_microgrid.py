"""DC-microgrid loads and sources (issue 20): schema, simulator wiring, stability verdict.

The plant's accuracy against solve_ivp is tested in tests/test_microgrid_plant.py.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from boostnet.controllers import MPC, FixedDuty
from boostnet.errors import ConfigError
from boostnet.report.tables import STABILITY_RIPPLE, stability, stability_table
from boostnet.report.view import EvalView
from boostnet.scenario import load_scenario, parse_scenario
from boostnet.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "conf" / "scenario"
PAPER = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=20000.0, vin_v=70.0)
SMALL_C = dict(PAPER, c_f=100e-6)
MICROGRID = ("cpl_step", "zip_mixed", "pulsed_load", "pv_sag", "cpl_startup")


def sc(**kw):
    base = dict(name="m", duration_s=0.02, vref_v=[[0.0, 95.0]], initial={"vc_v": 95.0, "il_a": 6.0})
    return parse_scenario({**base, **kw})


def test_shipped_microgrid_scenarios_parse_and_say_what_they_are():
    for name in MICROGRID:
        s = load_scenario(name, SCEN)
        assert s.zip_load or s.pv, name
        assert s.check_timing(PAPER["fs_hz"], name) == 16000
    pulsed = load_scenario("pulsed_load", SCEN)
    on = [(t, p) for t, p in zip(pulsed.load_w.time_s, pulsed.load_w.value) if p > 0]
    assert len(on) == 10 and all(p == 1000.0 for _, p in on)
    offs = [t for t, p in zip(pulsed.load_w.time_s, pulsed.load_w.value) if p == 0 and t > 0]
    assert np.allclose(np.array(offs) - np.array([t for t, _ in on]), 0.005)  # 5 ms pulses
    assert np.allclose(np.diff([t for t, _ in on]), 0.05)  # every 50 ms
    assert load_scenario("cpl_step", SCEN).load_w.value == (0.0, 500.0, 1000.0)


def test_to_dict_round_trips_and_keeps_resistor_scenarios_unchanged():
    for name in (*MICROGRID, "paper_normal", "vin_sag"):
        s = load_scenario(name, SCEN)
        again = parse_scenario(s.to_dict())
        assert again.to_dict() == s.to_dict(), name
        assert again.event_times() == s.event_times()
    # a resistor-only scenario's record has no microgrid key (evaluate/meta.json unchanged)
    assert not {"load_a", "load_w", "load_cutout_v", "source"} & set(
        load_scenario("paper_normal", SCEN).to_dict()
    )


def test_truncated_cuts_the_new_signals():
    s = load_scenario("pulsed_load", SCEN).truncated(0.36)
    assert s.load_w.time_s[-1] == 0.355 and s.event_times()[-1] == 0.355
    p = load_scenario("pv_sag", SCEN).truncated(0.5)
    assert p.source.irradiance.time_s == (0.0, 0.4)


@pytest.mark.parametrize(
    "kw, key, allowed",
    [
        (dict(load_w=[[0.0, -1.0]], load_cutout_v=50), "load_w", "a power >= 0 W"),
        (dict(load_a=[[0.0, float("nan")]], load_cutout_v=50), "load_a", "a current >= 0 A"),
        (dict(load_w=[[0.0, 500.0]]), "load_cutout_v", "cut-out voltage in (0, min Vref)"),
        (dict(load_a=[[0.0, 1.0]], load_cutout_v=None), "load_cutout_v", "cut-out voltage"),
        (dict(load_w=[[0.0, 500.0]], load_cutout_v=-5), "load_cutout_v", "(0, 95)"),
        (dict(load_w=[[0.0, 500.0]], load_cutout_v=95.0), "load_cutout_v", "(0, 95)"),
        (dict(load_w=[[0.0, 500.0]], load_cutout_v=True), "load_cutout_v", "(0, 95)"),
        (
            dict(load_ohm=[[0.0, 20.0]], source={"pv_iv": [[0.0, 80.0], [5.0, 81.0], [9.0, 0.0]]}),
            "pv_iv",
            "monotone",
        ),
        (dict(load_ohm=[[0.0, 20.0]], source={"pv_iv": [[1.0, 80.0], [9.0, 0.0]]}), "pv_iv", "from 0.0"),
        (
            dict(load_ohm=[[0.0, 20.0]], source={"pv_iv": [[0.0, 80.0], [9.0, 80.0]]}),
            "pv_iv",
            "falls somewhere",
        ),
        (dict(load_ohm=[[0.0, 20.0]], source={"pv_iv": [[0.0, 80.0]]}), "pv_iv", ">= 2"),
        (dict(load_ohm=[[0.0, 20.0]], source={"pv_iv": [[0.0, 80.0], [9.0, -1.0]]}), "pv_iv", ">= 0 V"),
        (dict(load_ohm=[[0.0, 20.0]], source={"pv_iv": [[0.0, 99.0], [9.0, 0.0]]}), "vref_v", "step down"),
        (dict(load_ohm=[[0.0, 20.0]], source={"irradiance": [[0.0, 0.5]]}), "irradiance", "pv_iv beside"),
        (
            dict(
                load_ohm=[[0.0, 20.0]],
                source={"pv_iv": [[0.0, 80.0], [9.0, 0.0]], "irradiance": [[0.0, 3.0]]},
            ),
            "irradiance",
            "(0, 2]",
        ),
        (dict(load_ohm=[[0.0, 20.0]], source={"r_ohm": -1.0}), "r_ohm", "[0, 1000] ohm"),
        (dict(load_ohm=[[0.0, 20.0]], source={"r_ohm": 1e300}), "r_ohm", "[0, 1000] ohm"),
        (dict(load_ohm=[[0.0, 20.0]], source={"r_ohm": float("nan")}), "r_ohm", "[0, 1000] ohm"),
        (dict(load_ohm=[[0.0, 20.0]], source={"vin_ramp": "yes"}), "vin_ramp", "true or false"),
        (dict(load_ohm=[[0.0, 20.0]], source={"r_ohm": 0.1, "bogus": 1}), "source.bogus", "one of the keys"),
        (dict(load_ohm=[[0.0, 20.0]], source=[1, 2]), "source", "a mapping"),
        # a ramp that crosses Vref between its points is caught at the segment's end
        (
            dict(load_ohm=[[0.0, 20.0]], vin_v=[[0.0, 70.0], [0.01, 99.0]], source={"vin_ramp": True}),
            "vref_v",
            "step down",
        ),
    ],
)
def test_refusals_name_the_key_and_what_is_allowed(kw, key, allowed):
    with pytest.raises(ConfigError) as err:
        sc(**kw)
    msg = str(err.value)
    assert key in msg and allowed in msg and "\n" not in msg, msg


@pytest.mark.parametrize("plant", [{"rl_scale": 1e300}, {"rl_ohm": 1e300}, {"rl_scale": 12501.0}])
def test_a_true_series_resistance_beyond_1_kohm_is_refused(plant):
    """rl_ohm = 1e300 overflowed the mode maps into numpy warnings and NaN; a *_scale factor is checked
    on the model it scales (0.08 ohm x 12 501 = 1000.08 ohm)."""
    with pytest.raises(ConfigError) as err:
        simulate([sc(load_ohm=[[0.0, 20.0]], plant=plant)], MPC(), PAPER)
    msg = str(err.value)
    assert f"plant.{next(iter(plant))}" in msg and "[0, 1000] ohm" in msg and "\n" not in msg
    simulate([sc(duration_s=0.001, load_ohm=[[0.0, 20.0]], plant={"rl_scale": 12500.0})], MPC(), PAPER)


def test_a_ramp_is_linear_and_a_step_schedule_is_not():
    ramp = sc(load_ohm=[[0.0, 20.0]], vin_v=[[0.0, 70.0], [0.01, 60.0]], source={"vin_ramp": True})
    steps = sc(load_ohm=[[0.0, 20.0]], vin_v=[[0.0, 70.0], [0.01, 60.0]])
    r = simulate([ramp, steps], FixedDuty(0.3), PAPER)
    k = np.arange(0, 400)
    expect = 70.0 - 10.0 * (k + 0.5) / 200.0  # the period's midpoint
    assert np.allclose(r.vin_v[k[:200], 0], expect[:200], atol=1e-12)
    assert np.all(r.vin_v[:200, 1] == 70.0) and np.all(r.vin_v[200:400, 1] == 60.0)


def test_a_ramped_row_is_seen_by_the_controllers_whatever_else_the_batch_holds():
    """The input voltage a controller measures on a ramped source (no series resistance) followed
    the ramp only in batches without a source resistance or PV row: beside pv_sag it stayed at the
    ramp's first value (the plant's and the controllers' arrays were one object in one case, two in
    the other). Alone or beside pv_sag, the ramped row's run is now the same, bit for bit."""
    seen = []

    class Spy(MPC):
        def decide(self, vc_v, il_a, vref_v, ctx):
            seen.append(float(ctx.vin_v[0]))
            return super().decide(vc_v, il_a, vref_v, ctx)

    ramp = sc(load_ohm=[[0.0, 20.0]], vin_v=[[0.0, 70.0], [0.01, 60.0]], source={"vin_ramp": True})
    alone = simulate([ramp], Spy(), PAPER)
    alone_seen, seen[:] = list(seen), []
    mixed = simulate([ramp, load_scenario("pv_sag", SCEN).truncated(ramp.duration_s)], Spy(), PAPER)
    assert alone_seen[150] < 70.0 - 5.0 and seen == alone_seen  # it follows the ramp, in both batches
    for f in ("vc_v", "il_a", "s", "vin_v"):
        assert getattr(alone, f).tobytes() == getattr(mixed, f)[:, :1].tobytes(), f


def test_resistor_rows_of_a_microgrid_batch_are_bit_identical_to_a_resistor_batch():
    names = ["paper_load_double", "vin_sag", "light_load_dcm"]
    plain = [load_scenario(n, SCEN).truncated(0.1) for n in names]
    mixed = plain + [load_scenario(n, SCEN).truncated(0.1) for n in ("cpl_startup", "pv_sag")]
    a = simulate(plain, MPC(), PAPER)
    b = simulate(mixed, MPC(), PAPER)
    for f in ("vc_v", "il_a", "s", "load_ohm", "vin_v"):
        assert getattr(a, f).tobytes() == getattr(b, f)[:, :3].tobytes(), f
    assert a.load_cuts is None and b.load_cuts is not None


def test_the_controllers_see_terminal_voltage_and_the_measured_load_current():
    seen = {}

    class Spy(FixedDuty):
        def decide(self, vc_v, il_a, vref_v, ctx):
            seen.setdefault("vin", []).append(ctx.vin_v.copy())
            seen.setdefault("io", []).append(vc_v * ctx.g_s)
            seen.setdefault("v", []).append(vc_v.copy())
            seen.setdefault("i", []).append(il_a.copy())
            return super().decide(vc_v, il_a, vref_v, ctx)

    s = [
        sc(load_ohm=[[0.0, 40.0]], load_a=[[0.0, 1.5]], load_w=[[0.0, 300.0]], load_cutout_v=50),
        sc(load_ohm=[[0.0, 20.0]], source={"r_ohm": 0.5}),
    ]
    r = simulate(s, Spy(0.3), PAPER)
    v, i = np.array(seen["v"]), np.array(seen["i"])
    io = np.array(seen["io"])[:, 0]
    assert np.allclose(io, v[:, 0] / 40.0 + 1.5 + 300.0 / v[:, 0], rtol=1e-12)
    assert np.allclose(np.array(seen["vin"])[:, 1], 70.0 - 0.5 * i[:, 1], rtol=1e-12)
    # traces: the terminal voltage, and the load as the resistance it presents
    assert np.allclose(r.vin_v[:, 1], 70.0 - 0.5 * r.il_a[:, 1])
    assert np.allclose(r.load_ohm[:, 0], r.vc_v[:, 0] / (r.vc_v[:, 0] / 40 + 1.5 + 300 / r.vc_v[:, 0]))


def test_cut_out_is_recorded_and_re_armed_by_the_next_step():
    # duty 1: the switch holds on, C dv/dt = -P/v, from 95 V to the 60 V cut-out in
    # t = C (95^2 - 60^2) / (2 P) = 2.71 ms at 100 uF and 1 kW (the pulse re-arms it at 10 ms).
    s = sc(
        duration_s=0.02,
        load_w=[[0.0, 1000.0], [0.01, 0.0], [0.012, 1000.0]],
        load_cutout_v=60.0,
        initial={"vc_v": 95.0, "il_a": 0.0},
    )
    r = simulate([s], FixedDuty(1.0), SMALL_C)
    t_cut = SMALL_C["c_f"] * (95.0**2 - 60.0**2) / (2 * 1000.0)
    assert abs(r.load_cut_at_s[0] - t_cut) <= 2 / SMALL_C["fs_hz"], (r.load_cut_at_s[0], t_cut)
    k = int(round(r.load_cut_at_s[0] * SMALL_C["fs_hz"]))
    assert np.all(np.diff(r.vc_v[k + 1 : 200, 0]) == 0.0)  # nothing else draws: v holds
    # the 12 ms step re-arms it; v is still below 60 V, so it cuts out again at once
    assert r.load_cuts[0] == 2
    assert r.load_ohm[k + 1, 0] == math.inf and np.isfinite(r.load_ohm[k - 1, 0])


def _view(rows, scenario=None):
    df = pd.DataFrame(rows, columns=["controller", "scenario", "segment", "metric", "value"])
    meta = {"scenarios": {"cpl": scenario or load_scenario("cpl_step", SCEN).to_dict()}, "diverged": {}}
    return EvalView(df, meta)


def _rows(c, err=0.0, ripple=0.005, cuts=0.0, div=0.0):
    out = []
    for g in range(3):
        out += [
            (c, "cpl", g, "steady_state_error_v", err if g == 2 else 0.0),
            (c, "cpl", g, "ripple_pp_v", ripple if g == 2 else 0.0),
            (c, "cpl", g, "diverged", div),
            (c, "cpl", g, "v_min_v", (70.0, 94.1, 93.2)[g]),
        ]
    return out + [
        (c, "cpl", 0, "load_cuts", cuts),
        (c, "cpl", 0, "load_cut_at_s", 0.3012 if cuts else float("nan")),
    ]


def test_stability_verdict_each_rule_can_fail():
    band = 0.02
    lim = STABILITY_RIPPLE * 95.0
    ev = _view(
        _rows("ok", err=-1.8)
        + _rows("off", err=-1.95)
        + _rows("osc", ripple=1.01 * lim)
        + _rows("edge", ripple=0.99 * lim)
        + _rows("cut", cuts=1)
        + _rows("div", div=1.0)
        + _rows("nan", err=float("nan"))
        + _rows("offosc", err=30.0, ripple=5.0)  # an oscillation is unstable, wherever it sits
    )
    got = {
        c: stability(ev, c, "cpl", band) for c in ("ok", "off", "osc", "edge", "cut", "div", "nan", "offosc")
    }
    assert got["ok"] == ("stable", "min 93.2 V")  # after start-up: segment 0's 70 V is left out
    assert got["edge"][0] == "stable"
    assert got["off"] == ("off", "ends -1.95 V off Vref")
    assert got["osc"][0] == "unstable" and got["osc"][1].startswith("oscillates")
    assert got["offosc"][0] == "unstable"
    assert got["cut"] == ("unstable", "load cut out at 301.2 ms (1x)")
    assert got["div"] == ("unstable", "diverged")
    assert got["nan"] == ("off", "no steady state")
    table = stability_table(ev, band)
    assert table is not None and len(table.rows) == 1
    cells = dict(zip(table.columns, table.rows[0]))
    assert cells["ok"].startswith("✓ stable") and cells["cut"].startswith("✗ unstable: load cut out")
    assert cells["off"].startswith("○ ends")


def test_no_stability_table_without_microgrid_scenarios():
    d = load_scenario("paper_normal", SCEN).to_dict()
    df = pd.DataFrame(
        [("mpc", "paper_normal", 0, "steady_state_error_v", 0.0)],
        columns=["controller", "scenario", "segment", "metric", "value"],
    )
    assert stability_table(EvalView(df, {"scenarios": {"paper_normal": d}}), 0.02) is None


def test_microgrid_metrics_rows():
    s = sc(load_w=[[0.0, 400.0]], load_cutout_v=50, load_ohm=[[0.0, 40.0]])
    r = simulate([s, sc(load_ohm=[[0.0, 20.0]])], MPC(), PAPER)
    m = r.metrics()
    mg = m[m["metric"].isin(["load_cuts", "load_cut_at_s", "v_min_v"])]
    assert set(mg["scenario"]) == {"m"} or len(set(mg["scenario"])) == 1
    vals = dict(zip(mg["metric"], mg["value"]))
    assert vals["load_cuts"] == 0.0 and math.isnan(vals["load_cut_at_s"])
    assert vals["v_min_v"] == np.nanmin(r.vc_v[:, 0])  # one segment: its minimum is the run's
    two = simulate([sc(load_w=[[0.0, 400.0], [0.01, 800.0]], load_cutout_v=50)], MPC(), PAPER).metrics()
    lows = two[two["metric"] == "v_min_v"].sort_values("segment")["value"].to_numpy()
    res_v = simulate([sc(load_w=[[0.0, 400.0], [0.01, 800.0]], load_cutout_v=50)], MPC(), PAPER).vc_v[:, 0]
    assert lows.tolist() == [res_v[:200].min(), res_v[200:].min()]
