"""Tests for boostnet.metrics against hand-computed signals."""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from boostnet.controllers import MPC, FixedDuty
from boostnet.metrics import (
    METRICS,
    RESULT_COLUMNS,
    batch_metrics,
    result_metrics,
    run_metrics,
    sample_period,
    segment_bounds,
)
from boostnet.scenario import parse_scenario
from boostnet.simulation import TRACE_COLUMNS, any_out_of_range, out_of_range, simulate

T = 50e-6


def tgrid(n_samples: int) -> np.ndarray:
    return np.arange(n_samples) * T


def as_dict(rows):
    """{(segment, metric): value}"""
    return {(r["segment"], r["metric"]): r["value"] for r in rows}


def metrics_of(v, vref, *, il=None, s=None, events=(), **kw):
    v = np.asarray(v, float)
    t = tgrid(v.size)
    il = np.zeros_like(v) if il is None else il
    s = np.zeros_like(v) if s is None else s
    return as_dict(run_metrics(t, v, il, s, vref, list(events), **kw))


# ---------------------------------------------------------------------------
# segments
# ---------------------------------------------------------------------------


def test_sample_period():
    assert sample_period(tgrid(1001)) == pytest.approx(T, rel=1e-12)
    with pytest.raises(ValueError):
        sample_period([0.0])


def test_segment_bounds_several_events():
    t = tgrid(1000)  # 0 .. 49.95 ms
    # unsorted; 0, negative, beyond the end, at the end, nan are ignored;
    # 0.020001 (off grid, nearest sample 400) and 0.030030 (-> 601)
    events = [0.030030, 0.01, 0.0, -1.0, 0.020001, 0.06, t[-1], float("nan")]
    assert segment_bounds(t, events) == [(0, 200), (200, 400), (400, 601), (601, 1000)]


def test_segment_bounds_no_events_and_merging():
    t = tgrid(100)
    assert segment_bounds(t, []) == [(0, 100)]
    assert segment_bounds(t, None) == [(0, 100)]
    # two events on the same sample merge; an event at T/4 maps to sample 0
    assert segment_bounds(t, [10 * T, 10 * T + T / 4, T / 4]) == [(0, 10), (10, 100)]
    # tie at half a sample goes to the later sample, event near the end
    assert segment_bounds(t, [10.5 * T, 98.8 * T]) == [(0, 11), (11, 99), (99, 100)]


def test_segment_bounds_cover_all_samples():
    t = tgrid(537)
    rng = np.random.default_rng(0)
    b = segment_bounds(t, rng.uniform(-0.01, 0.04, size=20))
    assert b[0][0] == 0 and b[-1][1] == 537
    for (a0, b0), (a1, b1) in zip(b[:-1], b[1:]):
        assert b0 == a1 and a0 < b0 and a1 < b1


# ---------------------------------------------------------------------------
# first-order step response
# ---------------------------------------------------------------------------


def test_first_order_step():
    vref, v0, tau = 95.0, 70.0, 1e-3
    t = tgrid(401)  # 20 ms
    v = vref - (vref - v0) * np.exp(-t / tau)
    m = metrics_of(v, vref)

    ts = tau * math.log((vref - v0) / (0.02 * vref))
    assert -1e-12 <= m[0, "settling_time_s"] - ts <= T + 1e-12
    assert abs(m[0, "rise_time_s"] - tau * math.log(9.0)) <= T + 1e-12
    assert m[0, "overshoot_pct"] == 0.0
    # a monotone approach from below has no undershoot (measured from the band after entry)
    assert m[0, "undershoot_pct"] == 0.0
    # steady window = last 10 ms = last 200 samples; the drift from its half means
    e = -(vref - v0) * np.exp(-t[-200:] / tau)
    assert m[0, "steady_state_error_v"] == pytest.approx(e.mean(), rel=1e-9)
    tw = t[-200:]
    drift = (e[100:].mean() - e[:100].mean()) / (tw[100:].mean() - tw[:100].mean())
    assert m[0, "drift_v_per_s"] == pytest.approx(drift, rel=1e-9) and drift > 0
    rest = e - drift * (tw - tw[0])
    assert m[0, "ripple_pp_v"] == pytest.approx(rest.max() - rest.min(), rel=1e-6)
    assert m[0, "iae_vs"] == pytest.approx(np.sum(np.abs(v - vref)) * T, rel=1e-12)
    assert m[0, "rmse_v"] == pytest.approx(np.sqrt(np.mean((v - vref) ** 2)), rel=1e-12)
    assert m[0, "diverged"] == 0.0
    assert (0, "mpc_agreement") not in m


def test_step_down_rise_time_and_small_step():
    vref, v0, tau = 48.0, 60.0, 0.5e-3
    t = tgrid(401)
    v = vref - (vref - v0) * np.exp(-t / tau)
    m = metrics_of(v, vref)
    assert abs(m[0, "rise_time_s"] - tau * math.log(9.0)) <= T + 1e-12
    assert m[0, "overshoot_pct"] == 0.0  # a monotone fall to the reference (issue 28: was 25 %)
    # step smaller than 1 % of vref -> no rise time
    v_small = vref - 0.3 * np.exp(-t / tau)
    m = metrics_of(v_small, vref)
    assert math.isnan(m[0, "rise_time_s"])
    assert m[0, "settling_time_s"] == 0.0  # inside the band throughout


# ---------------------------------------------------------------------------
# ripple, switching frequency, duty
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("phase", [0, 3, 7])
def test_square_wave_ripple_and_frequency(phase):
    n = 400  # 20 ms, steady window = last 200 samples
    k = np.arange(n) + phase
    s = ((k % 10) < 5).astype(float)  # period 10 samples = 500 us -> 2 kHz
    v = 48.0 + 0.5 * (2 * s - 1)
    m = metrics_of(v, 48.0, s=s)
    assert m[0, "ripple_pp_v"] == pytest.approx(1.0, abs=1e-12)
    assert m[0, "switching_freq_hz"] == pytest.approx(2000.0, rel=1e-9)
    assert m[0, "duty_mean"] == pytest.approx(0.5)
    assert m[0, "steady_state_error_v"] == pytest.approx(0.0, abs=1e-12)
    assert m[0, "settling_time_s"] == 0.0


def test_switching_frequency_window_duration():
    # 5 ms window = 100 samples; period 20 samples -> 1 kHz
    n = 300
    s = ((np.arange(n) % 20) < 4).astype(float)
    m = metrics_of(np.full(n, 24.0), 24.0, s=s, steady_window_s=0.005)
    assert m[0, "switching_freq_hz"] == pytest.approx(1000.0, rel=1e-9)
    assert m[0, "duty_mean"] == pytest.approx(0.2)


def test_pwm_switching_frequency():
    n = 400
    duty = np.full(n, 0.4)
    m = metrics_of(np.full(n, 48.0), 48.0, s=duty, pwm=True)
    assert m[0, "switching_freq_hz"] == pytest.approx(1 / T, rel=1e-9)
    assert m[0, "duty_mean"] == pytest.approx(0.4)
    # saturated periods (duty 0 or 1) have no turn-on inside the period
    duty[1::2] = 1.0
    duty[::4] = 0.0
    m = metrics_of(np.full(n, 48.0), 48.0, s=duty, pwm=True)
    assert m[0, "switching_freq_hz"] == pytest.approx(0.25 / T, rel=1e-9)
    # same signal read as a switching controller: ON = s >= 0.5
    m = metrics_of(np.full(n, 48.0), 48.0, s=duty, pwm=False)
    # pattern 0, 1, 0.4, 1 -> OFF ON OFF ON: two OFF->ON per 4 samples
    assert m[0, "switching_freq_hz"] == pytest.approx(0.5 / T, rel=1e-9)


# ---------------------------------------------------------------------------
# overshoot, undershoot, settling
# ---------------------------------------------------------------------------


def test_known_overshoot():
    n = 400
    vref = 50.0
    v = np.full(n, vref)
    v[40:61] = vref + 5.0 * (1 - np.abs(np.arange(40, 61) - 50) / 10)  # peak +5 V at k=50
    m = metrics_of(v, vref)
    assert m[0, "overshoot_pct"] == pytest.approx(10.0)
    assert m[0, "undershoot_pct"] == 0.0
    # band +-1 V: last outside sample is k=57 (v = 51.5) -> settles at k=58
    assert m[0, "settling_time_s"] == pytest.approx(58 * T)


def test_never_settles():
    t = tgrid(400)
    vref = 48.0
    v = vref + 5.0 * np.sin(2 * np.pi * 1000 * t)  # +-10 %, outside at the end
    v[-1] = vref + 3.0
    m = metrics_of(v, vref)
    assert math.isnan(m[0, "settling_time_s"])
    ramp = vref * (1 + 0.05 * t / t[-1])
    m = metrics_of(ramp, vref)
    assert math.isnan(m[0, "settling_time_s"])
    assert m[0, "undershoot_pct"] == 0.0


def test_undershoot_after_load_step():
    n = 800  # 40 ms, load step at 20 ms
    t = tgrid(n)
    vref, D, tau = 48.0, 3.0, 1e-3  # dip of 3 V peaking tau after the step
    te = 0.02
    v = np.full(n, vref)
    tp = t - te
    after = tp >= -T / 2
    tp = np.where(after, np.maximum(tp, 0.0), 0.0)
    v = vref - np.where(after, D * (tp / tau) * np.exp(1 - tp / tau), 0.0)
    m = metrics_of(v, vref, events=[te])
    assert m[0, "undershoot_pct"] == 0.0 and m[0, "settling_time_s"] == 0.0
    assert m[1, "undershoot_pct"] == pytest.approx(100 * D / vref, rel=1e-9)
    assert m[1, "overshoot_pct"] == 0.0
    assert 0 < m[1, "settling_time_s"] < 0.02
    assert math.isnan(m[1, "rise_time_s"])


def test_startup_is_not_an_undershoot_but_later_dip_is():
    vref, v0, tau = 95.0, 70.0, 1e-3
    t = tgrid(400)
    v = vref - (vref - v0) * np.exp(-t / tau)
    v[300:310] -= 10.0  # a dip after settling: 10 V + residual
    m = metrics_of(v, vref)
    expected = 100 * np.max(vref - v[300:310]) / vref - 2.0  # below the band's lower edge
    assert m[0, "undershoot_pct"] == pytest.approx(expected)
    # start-up ramp alone is not counted
    assert expected < 100 * (vref - v0) / vref


def test_reference_step_segment_uses_new_reference():
    n = 600
    t = tgrid(n)
    te = 0.01  # sample 200
    vref = np.where(t >= te - T / 2, 60.0, 48.0)
    tau = 1e-3
    v = np.where(t >= te - T / 2, 60.0 - 12.0 * np.exp(-(t - te) / tau), 48.0)
    m = metrics_of(v, vref, events=[te])
    assert m[0, "settling_time_s"] == 0.0
    ts = tau * math.log(12.0 / (0.02 * 60.0))
    assert -1e-12 <= m[1, "settling_time_s"] - ts <= T + 1e-12
    assert abs(m[1, "rise_time_s"] - tau * math.log(9)) <= T + 1e-12


# ---------------------------------------------------------------------------
# integral errors, peak current, agreement, divergence
# ---------------------------------------------------------------------------


def test_iae_constant_error():
    n = 300
    m = metrics_of(np.full(n, 48.5), 48.0, il=np.linspace(0, 7, n), events=[100 * T])
    assert m[0, "iae_vs"] == pytest.approx(0.5 * 100 * T)
    assert m[1, "iae_vs"] == pytest.approx(0.5 * 200 * T)
    assert m[1, "rmse_v"] == pytest.approx(0.5)
    assert m[1, "steady_state_error_v"] == pytest.approx(0.5)
    assert m[0, "peak_il_a"] == pytest.approx(7 * 99 / 299)
    assert m[1, "peak_il_a"] == pytest.approx(7.0)


def test_mpc_agreement():
    n = 400
    agree = np.zeros(n, bool)
    agree[:200:2] = True  # segment 0: 50 %
    agree[200:350] = True  # segment 1: 75 %
    m = metrics_of(np.full(n, 48.0), 48.0, events=[200 * T], agree=agree)
    assert m[0, "mpc_agreement"] == pytest.approx(0.5)
    assert m[1, "mpc_agreement"] == pytest.approx(0.75)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e6])
def test_diverged(bad):
    n = 400
    v = np.full(n, 48.0)
    v[250:] = bad
    il = np.ones(n)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = metrics_of(v, 48.0, il=il, events=[200 * T])
    assert m[0, "diverged"] == 0.0
    assert m[1, "diverged"] == 1.0
    assert m[0, "settling_time_s"] == 0.0
    assert math.isnan(m[1, "settling_time_s"])
    assert all(isinstance(val, float) for val in m.values())


def test_diverged_all_nan_and_current():
    n = 100
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = metrics_of(np.full(n, np.nan), 48.0, il=np.full(n, np.nan), s=np.full(n, np.nan))
    assert m[0, "diverged"] == 1.0
    for k in ("settling_time_s", "overshoot_pct", "ripple_pp_v", "iae_vs", "rmse_v", "peak_il_a"):
        assert math.isnan(m[0, k]), k
    assert m[0, "switching_freq_hz"] == 0.0
    il = np.ones(n)
    il[5] = np.inf
    m = metrics_of(np.full(n, 48.0), 48.0, il=il)
    assert m[0, "diverged"] == 1.0
    assert m[0, "peak_il_a"] == 1.0
    m = metrics_of(np.full(n, 48.0), 48.0, diverge_v=40.0)
    assert m[0, "diverged"] == 1.0


@pytest.mark.parametrize(
    "vc, il, out",
    [
        ([48.0, 47.0], [1.0, -2.0], False),
        ([100.0, -100.0], [1e4, -1e4], False),  # on the bounds is inside (<=)
        ([48.0, 100.000001], [1.0, 1.0], True),
        ([-101.0, 48.0], [1.0, 1.0], True),
        ([48.0, 48.0], [1.0, -10000.01], True),  # the current limit: 100 A per volt of diverge_v
        ([np.nan, 48.0], [1.0, 1.0], True),
        ([48.0, 48.0], [1.0, np.nan], True),
        ([48.0, np.inf], [1.0, 1.0], True),
        ([], [], False),
    ],
)
def test_the_watchdogs_one_reduction_is_the_element_wise_divergence_rule(vc, il, out):
    """any_out_of_range (the watchdog's common case) against hand-worked cases at diverge_v = 100 V,
    and against out_of_range row by row."""
    vc, il = np.array(vc, dtype=float), np.array(il, dtype=float)
    assert any_out_of_range(vc, il, 100.0) is out
    assert bool(out_of_range(vc, il, 100.0).any()) is out


# ---------------------------------------------------------------------------
# frames and batches
# ---------------------------------------------------------------------------


PLANT = {"l_h": 0.01, "c_f": 0.1, "rl_ohm": 0.08, "fs_hz": 20000.0}


def _scenario(name, duration_s, vref, load, **extra):
    return parse_scenario({"name": name, "duration_s": duration_s, "vref_v": vref, "load_ohm": load, **extra})


@pytest.fixture(scope="module")
def mpc_run():
    """Two scenarios of different lengths (one without events), MPC acting, a horizon-2 MPC as shadow."""
    scs = [
        _scenario("load_step", 0.04, [[0.0, 95.0]], [[0.0, 20.0], [0.02, 10.0]]),
        _scenario("plain", 0.025, [[0.0, 90.0]], [[0.0, 20.0]]),
    ]
    return simulate(scs, MPC(), PLANT, shadow=MPC(horizon=2), on_diverge="record")


def _stage_frames(res, pwm, band, window, diverge_v):
    """The evaluate stage's run_frames as it was written (the reference of result_metrics/traces)."""
    traces, metrics = [], []
    for b, sc in enumerate(res.scenarios):
        n = res.n_steps[b] + 1
        col = {k: getattr(res, k)[:n, b] for k in ("vref_v", "vc_v", "il_a", "s", "load_ohm")}
        traces.append(
            pd.DataFrame({"controller": res.controller, "scenario": sc.name, "t_s": res.t_s[:n], **col})
        )
        agree = res.agree[:n, b] if res.agree is not None else None
        rows = run_metrics(
            res.t_s[:n],
            col["vc_v"],
            col["il_a"],
            col["s"],
            col["vref_v"],
            sc.event_times(),
            pwm=pwm,
            agree=agree,
            band=band,
            steady_window_s=window,
            diverge_v=diverge_v,
        )
        seg0 = {r["metric"]: r["value"] for r in rows if r["segment"] == 0}
        k_end = round(sc.event_times()[0] / res.t_s[1]) if sc.event_times() else n
        v_ss = col["vref_v"][k_end - 1] + seg0["steady_state_error_v"]
        rows.append(
            {"segment": 0, "metric": "failed_to_boost", "value": float(not v_ss > sc.vin_v.value[0] + 1.0)}
        )
        metrics.append(pd.DataFrame(rows).assign(controller=res.controller, scenario=sc.name))
    return (
        pd.concat(traces, ignore_index=True),
        pd.concat(metrics, ignore_index=True)[["controller", "scenario", "segment", "metric", "value"]],
    )


def test_run_result_traces_and_metrics_equal_the_evaluate_stage(mpc_run):
    res = mpc_run
    traces, metrics = _stage_frames(res, False, 0.03, 0.005, 500.0)
    pd.testing.assert_frame_equal(res.traces(), traces)
    got = result_metrics(res, band=0.03, steady_window_s=0.005, diverge_v=500.0, failed_to_boost=True)
    pd.testing.assert_frame_equal(got, metrics)
    assert (
        tuple(got.columns) == RESULT_COLUMNS
        and got.segment.dtype == np.int64
        and got.value.dtype == np.float64
    )
    assert list(res.trace(0).columns) == ["controller", "scenario", "t_s", *TRACE_COLUMNS]
    assert len(res.trace(1)) == res.samples(1) == 501 and len(res.trace(0)) == 801


def test_run_result_one_scenario_options(mpc_run):
    res = mpc_run
    one = result_metrics(res, 0, controller="x", segment_vref=True)
    assert set(one.controller) == {"x"} and set(one.scenario) == {"load_step"}
    names = list(METRICS)
    assert list(one.metric) == names + names + ["vref_v", "vref_v"]  # two segments, then their references
    assert list(one.value[-2:]) == [95.0, 95.0]
    n = res.samples(0)
    rows = run_metrics(
        res.t_s[:n],
        res.vc_v[:n, 0],
        res.il_a[:n, 0],
        res.s[:n, 0],
        res.vref_v[:n, 0],
        res.scenarios[0].event_times(),
        agree=res.agree[:n, 0],
    )
    np.testing.assert_array_equal(one.value[:-2], [r["value"] for r in rows])
    tr = res.trace(0, ("vc_v", "agree"), every=10, ids=False)
    assert list(tr.columns) == ["t_s", "vc_v", "agree"] and len(tr) == 81
    np.testing.assert_array_equal(tr.vc_v, res.vc_v[:n:10, 0])
    assert res.traces(every=10, controller="y").controller.eq("y").all()


def test_agreement_until_divergence():
    """Open loop on a lossless unloaded plant diverges; agreement then counts the finite samples or all."""
    sc = _scenario("open", 0.1, [[0.0, 95.0]], [[0.0, float("inf")]])
    model = dict(PLANT, c_f=100e-6, rl_ohm=0.0)
    res = simulate([sc], FixedDuty(0.5), model, shadow=MPC(), on_diverge="record", diverge_v=200.0)
    assert res.diverged[0]
    n, fin = res.samples(0), np.isfinite(res.vc_v[: res.samples(0), 0])
    assert 0 < fin.sum() < n
    ag = res.agree[:n, 0]

    def get(df):
        return float(df.set_index("metric").value["mpc_agreement"])

    assert get(result_metrics(res, pwm=True)) == pytest.approx(ag.mean(), abs=1e-15)
    assert get(result_metrics(res, pwm=True, agree_until_diverged=True)) == pytest.approx(
        ag[fin].mean(), abs=1e-15
    )
    ftb = result_metrics(res, pwm=True, failed_to_boost=True)
    assert ftb.set_index("metric").value["failed_to_boost"] == 1.0
    traces, metrics = _stage_frames(res, True, 0.02, 0.01, 1000.0)
    pd.testing.assert_frame_equal(ftb, metrics)
    pd.testing.assert_frame_equal(res.traces(), traces)


def _random_runs(n, B, seed=1):
    rng = np.random.default_rng(seed)
    t = tgrid(n)
    tau = rng.uniform(2e-4, 3e-3, B)
    vref = np.where(t[:, None] >= 0.4 * t[-1], 60.0, 48.0) * np.ones((1, B))
    v = vref - 20 * np.exp(-t[:, None] / tau) + rng.normal(0, 0.2, (n, B))
    il = rng.uniform(0, 10, (n, B))
    s = (rng.uniform(size=(n, B)) < 0.4).astype(float)
    agree = rng.uniform(size=(n, B)) < 0.9
    v[n // 2 :, 3] = np.nan  # one diverging run
    return t, v, il, s, vref, agree


def test_batch_matches_run_metrics():
    n, B = 2000, 6
    t, v, il, s, vref, agree = _random_runs(n, B)
    events = [0.4 * t[-1], 0.7 * t[-1]]
    df = batch_metrics(t, v, il, s, vref, events, agree=agree)
    assert list(df.columns) == ["run", "segment", "metric", "value"]
    for b in range(B):
        one = pd.DataFrame(run_metrics(t, v[:, b], il[:, b], s[:, b], vref[:, b], events, agree=agree[:, b]))
        got = df[df.run == b].drop(columns="run").reset_index(drop=True)
        pd.testing.assert_frame_equal(got, one)
    # shared 1-D inputs broadcast over runs
    df2 = batch_metrics(t, v, il, s, vref[:, 0], events, agree=agree)
    pd.testing.assert_frame_equal(df, df2)


def test_batch_takes_run_metrics_options():
    n, B = 600, 4
    t, v, il, s, vref, _ = _random_runs(n, B)
    kw = {"pwm": True, "band": 0.05, "steady_window_s": 0.002, "diverge_v": 50.0}
    df = batch_metrics(t, v, il, s, vref, [0.5 * t[-1]], **kw)
    for b in range(B):
        one = pd.DataFrame(run_metrics(t, v[:, b], il[:, b], s[:, b], vref[:, b], [0.5 * t[-1]], **kw))
        # atol: ripple is a difference of ~50 V values, summed in another order per batch layout
        np.testing.assert_allclose(df[df.run == b].value, one.value, rtol=1e-12, atol=1e-10)
    with pytest.raises(TypeError):
        batch_metrics(t, v, il, s, vref, [], bands=0.05)


def test_batch_speed():
    n, B = 16_001, 50
    t, v, il, s, vref, agree = _random_runs(n, B)
    events = [0.2 * t[-1], 0.4 * t[-1], 0.6 * t[-1], 0.8 * t[-1]]
    t0 = time.perf_counter()
    df = batch_metrics(t, v, il, s, vref, events, agree=agree)
    elapsed = time.perf_counter() - t0
    assert len(df) == B * 5 * len(METRICS)
    assert elapsed < 1.0, elapsed


def test_bad_shapes_raise():
    t = tgrid(10)
    with pytest.raises(ValueError):
        run_metrics(t, np.zeros(9), np.zeros(10), np.zeros(10), 1.0, [])
    with pytest.raises(ValueError):
        batch_metrics(t, np.zeros(10), np.zeros(10), np.zeros(10), 1.0, [])


# ---------------------------------------------------------------------------
# property: never raises, sane ranges
# ---------------------------------------------------------------------------

_any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def _runs(draw):
    n = draw(st.integers(2, 60))

    def arr():
        return np.array(draw(st.lists(_any_float, min_size=n, max_size=n)))

    events = draw(st.lists(st.one_of(_any_float, st.floats(0, n * T)), max_size=5))
    vref = arr() if draw(st.booleans()) else draw(st.floats(1.0, 200.0))
    agree = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n))) if draw(st.booleans()) else None
    return dict(
        t=tgrid(n),
        v=arr(),
        il=arr(),
        s=arr(),
        vref=vref,
        events=events,
        agree=agree,
        pwm=draw(st.booleans()),
        steady=draw(st.floats(0.0, 0.01)),
    )


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_runs())
def test_property_never_raises(r):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rows = run_metrics(
            r["t"],
            r["v"],
            r["il"],
            r["s"],
            r["vref"],
            r["events"],
            pwm=r["pwm"],
            agree=r["agree"],
            steady_window_s=r["steady"],
        )
    m = as_dict(rows)
    bounds = segment_bounds(r["t"], r["events"])
    n_met = len(METRICS) - (r["agree"] is None)
    assert len(rows) == len(bounds) * n_met
    for i, (a, b) in enumerate(bounds):
        rp = m[i, "ripple_pp_v"]
        assert math.isnan(rp) or rp >= 0
        assert m[i, "diverged"] in (0.0, 1.0)
        if not np.all(np.isfinite(r["v"][a:b])):
            assert m[i, "diverged"] == 1.0
        st_ = m[i, "settling_time_s"]
        assert math.isnan(st_) or 0 <= st_ <= (b - a) * T
        for k in ("overshoot_pct", "undershoot_pct", "switching_freq_hz", "iae_vs", "rmse_v"):
            assert math.isnan(m[i, k]) or m[i, k] >= 0, k


# ---------------------------------------------------------------------------
# issue 16: the four metric edge cases, each on a hand-made signal
# ---------------------------------------------------------------------------


def test_a_run_that_ends_non_finite_has_nan_steady_state_error():
    v = np.full(400, 95.0)
    v[-5:] = np.nan  # dropped samples at the end: a diverged run
    m = metrics_of(v, 95.0)
    assert math.isnan(m[0, "steady_state_error_v"]) and math.isnan(m[0, "ripple_pp_v"])
    assert math.isnan(m[0, "drift_v_per_s"])
    assert metrics_of(np.full(400, 95.0), 95.0)[0, "steady_state_error_v"] == 0.0  # and not otherwise


def test_ripple_is_measured_around_the_trend_and_the_drift_is_its_own_metric():
    """3 mV peak-to-peak triangle at 1 kHz plus a 1 V/s ramp: ripple 3 mV (not 3 mV + 10 mV of
    drift over the 10 ms window), drift 1 V/s."""
    t = tgrid(400)
    k = np.arange(400) % 20  # 20 samples = 1 ms period, whole periods in each half-window
    tri = 0.003 * (np.abs(k - 10) / 10.0 - 0.5)
    v = 95.0 + tri + 1.0 * t
    m = metrics_of(v, 95.0)
    assert m[0, "ripple_pp_v"] == pytest.approx(0.003, rel=1e-9)
    assert m[0, "drift_v_per_s"] == pytest.approx(1.0, rel=1e-9)
    raw = v[-200:].max() - v[-200:].min()
    assert raw > 0.012  # what the metric used to report


def test_a_monotone_startup_has_no_undershoot_but_a_dip_below_the_band_has():
    t = tgrid(400)
    v = 95.0 - 25.0 * np.exp(-t / 1e-3)
    assert metrics_of(v, 95.0)[0, "undershoot_pct"] == 0.0
    v2 = v.copy()
    v2[300:305] = 95.0 * (1 - 0.05)  # 5 % below the reference, 3 % below the band edge
    assert metrics_of(v2, 95.0)[0, "undershoot_pct"] == pytest.approx(3.0, rel=1e-9)
    # a load step (the segment starts in the band) is measured from the reference, as before
    v3 = np.full(400, 95.0)
    v3[100:110] = 95.0 * 0.95
    assert metrics_of(v3, 95.0)[0, "undershoot_pct"] == pytest.approx(5.0, rel=1e-9)


def test_overshoot_is_given_relative_to_vref_and_relative_to_the_step():
    """A classical second-order step 70 -> 95 V, zeta = 0.3: 37.2 % of the step, 9.8 % of Vref."""
    zeta, wn = 0.3, 2 * np.pi * 200.0
    t = tgrid(4001)
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    v = 70.0 + 25.0 * y
    m = metrics_of(v, 95.0)
    mp = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))  # 37.23 %
    assert m[0, "overshoot_step_pct"] == pytest.approx(mp, abs=0.05)
    assert m[0, "overshoot_pct"] == pytest.approx(mp * 25.0 / 95.0, abs=0.02)
    # no reference step (a load step): the step-relative figure is undefined
    assert math.isnan(metrics_of(np.full(400, 95.0), 95.0)[0, "overshoot_step_pct"])


# ---------------------------------------------------------------------------
# issue 28: limit cycles seen, steps measured in their direction, a per-segment verdict
# ---------------------------------------------------------------------------


def _triangle(t, period, amp):
    """A symmetric triangle of period ``period``, +-amp, zero mean (peak at t = 0)."""
    ph = (t / period) % 1.0
    return amp * (4.0 * np.abs(ph - 0.5) - 1.0)


@pytest.mark.parametrize("shift_ms", [0.0, 11.0, 30.0])
def test_a_slow_triangle_limit_cycle_is_not_regulation(shift_ms):
    """The hysteresis controller's case: +-1.5 V around 95 V with a 45 ms period, inside the +-2 %
    band (+-1.9 V) throughout. The old 10 ms detrended window read ripple ~0 and 'regulates'."""
    t = tgrid(8001)  # 0.4 s, one segment: the oscillation window is the last 100 ms
    v = 95.0 + _triangle(t + 1e-3 * shift_ms, 0.045, 1.5)
    m = metrics_of(v, 95.0)
    assert m[0, "limit_cycle"] == 1.0 and m[0, "regulates"] == 0.0
    assert m[0, "osc_period_s"] == pytest.approx(0.045, abs=2 * T)
    assert m[0, "ripple_pp_v"] == pytest.approx(3.0, abs=0.01)  # no half cycle taken for a trend
    assert m[0, "settling_time_s"] == 0.0  # inside the band throughout: the band alone misses it


def test_the_oscillation_window_is_at_most_half_the_segment():
    """A 100 ms segment: the window is its last 50 ms, which still holds one 45 ms cycle."""
    t = tgrid(4000)
    v = 95.0 + _triangle(t, 0.045, 1.5)
    v[:2000] = 95.0  # the first segment is flat
    m = metrics_of(v, 95.0, events=[2000 * T])
    assert m[0, "regulates"] == 1.0 and m[0, "limit_cycle"] == 0.0
    assert m[1, "limit_cycle"] == 1.0 and m[1, "regulates"] == 0.0
    assert m[1, "osc_period_s"] == pytest.approx(0.045, abs=2 * T)
    # the window is a config: 10 ms is too short to see the cycle
    m = metrics_of(v, 95.0, events=[2000 * T], osc_window_s=0.01)
    assert m[1, "limit_cycle"] == 0.0


def test_clean_pwm_ripple_and_noise_still_regulate():
    t = tgrid(8001)
    k = np.arange(t.size)
    ripple = 0.01 * (((k % 4) < 2) - 0.5)  # 10 mV p-p at 5 kHz: the switching ripple
    m = metrics_of(95.0 + ripple, 95.0, s=((k % 4) < 2).astype(float))
    assert m[0, "regulates"] == 1.0 and m[0, "limit_cycle"] == 0.0
    assert math.isnan(m[0, "osc_period_s"])
    assert m[0, "ripple_pp_v"] == pytest.approx(0.01)
    # a 3 V p-p ripple at the switching rate (the 100 uF plant) is ripple, not a slow cycle
    m = metrics_of(95.0 + 300 * ripple, 95.0)
    assert m[0, "limit_cycle"] == 0.0 and m[0, "ripple_pp_v"] == pytest.approx(3.0)
    # white noise of 0.2 V sd: no slow oscillation either
    noise = np.random.default_rng(3).normal(0.0, 0.2, t.size)
    m = metrics_of(95.0 + noise, 95.0)
    assert m[0, "limit_cycle"] == 0.0 and m[0, "regulates"] == 1.0


def test_a_decaying_oscillation_is_not_a_limit_cycle_but_its_period_shows():
    t = tgrid(8001)
    v = 95.0 + 1.5 * np.exp(-(t - t[-1] + 0.1) / 0.06) * np.cos(2 * np.pi * t / 0.02)  # halves: 0.43
    m = metrics_of(v, 95.0)
    assert m[0, "limit_cycle"] == 0.0
    assert m[0, "osc_period_s"] == pytest.approx(0.02, rel=0.05)


def test_regulates_needs_the_whole_last_window_inside_the_band():
    t = tgrid(8001)
    v = np.full(t.size, 95.0)
    v[-1500] = 95.0 * 1.021  # one sample outside, 75 ms before the end: inside the 100 ms window
    m = metrics_of(v, 95.0)
    assert m[0, "regulates"] == 0.0 and m[0, "steady_state_error_v"] == 0.0  # the 10 ms window misses it
    v[-1500] = 95.0 * 1.019
    assert metrics_of(v, 95.0)[0, "regulates"] == 1.0


def test_regulates_is_per_segment():
    """A start-up that settles regulates in its own segment, whatever the next segment does."""
    t = tgrid(8000)
    v = 95.0 - 25.0 * np.exp(-t / 2e-3)
    v[4000:] = 95.0 + _triangle(t[4000:], 0.045, 1.5)
    m = metrics_of(v, 95.0, events=[4000 * T])
    assert m[0, "regulates"] == 1.0 and m[1, "regulates"] == 0.0


def test_a_monotone_fall_has_no_overshoot():
    """vref_step's 100 -> 95 V segment: the start above the reference is not an overshoot."""
    t = tgrid(4001)
    v = 95.0 + 5.0 * np.exp(-t / 2e-3)
    m = metrics_of(v, 95.0)
    assert m[0, "overshoot_pct"] == 0.0 and m[0, "undershoot_pct"] == 0.0
    assert m[0, "overshoot_step_pct"] == 0.0


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_overshoot_in_the_step_direction_and_undershoot_against_it(direction):
    """A step of 5 V (up or down) to 95 V that passes the reference by 1 V, then comes back 3 V
    beyond the band's other edge: overshoot 1 V, undershoot 3 V - 1.9 V (the band edge)."""
    n = 4000
    v = np.full(n, 95.0)
    v[:100] = 95.0 - direction * 5.0 * (1 - np.arange(100) / 100)
    v[100:200] = 95.0 + direction * 1.0  # past the reference in the step's direction
    v[2000:2010] = 95.0 - direction * 3.0  # against it
    m = metrics_of(v, 95.0)
    assert m[0, "overshoot_pct"] == pytest.approx(100 * 1.0 / 95.0)
    assert m[0, "overshoot_step_pct"] == pytest.approx(100 * 1.0 / 5.0)
    assert m[0, "undershoot_pct"] == pytest.approx(100 * (3.0 - 1.9) / 95.0)
    # load steps (no reference step) are measured from the reference both ways
    v = np.full(n, 95.0)
    v[2010:2100] = 94.0  # a dip (load added)
    v[3010:3100] = 95.5  # a rise (load removed)
    m = metrics_of(v, 95.0, events=[2000 * T, 3000 * T])
    assert m[1, "undershoot_pct"] == pytest.approx(100 / 95) and m[1, "overshoot_pct"] == 0.0
    assert m[2, "overshoot_pct"] == pytest.approx(50 / 95) and m[2, "undershoot_pct"] == 0.0


def test_transient_against_the_segments_own_final_value():
    """A droop 95 -> 94.36 V (no integral action): no transient when it is monotone; a dip to
    93.5 V on the way counts 0.86 V beyond the final value."""
    t = tgrid(4000)
    v = 94.36 + 0.64 * np.exp(-t / 2e-3)
    m = metrics_of(v, 95.0)
    assert m[0, "transient_pct"] == pytest.approx(0.0, abs=1e-9)
    assert m[0, "undershoot_pct"] == pytest.approx(100 * 0.64 / 95, rel=1e-3)  # the droop, from vref
    assert m[0, "steady_state_error_v"] == pytest.approx(-0.64, abs=1e-6)
    # settles to 94.36 within 0.1 % of vref (0.095 V): 0.64 exp(-t/tau) <= 0.095
    ts = 2e-3 * math.log(0.64 / 0.095)
    assert -1e-12 <= m[0, "settling_final_s"] - ts <= T + 1e-12
    v2 = v.copy()
    v2[40:60] = 93.5
    m = metrics_of(v2, 95.0)
    assert m[0, "transient_pct"] == pytest.approx(100 * 0.86 / 95, rel=1e-6)


def test_the_period_of_an_asymmetric_limit_cycle_counts_whole_periods():
    """A sawtooth (rise 5 ms, fall 25 ms, period 30 ms, 3 V p-p): the swings alternate 5-ish and
    25-ish ms apart; the period is taken over whole periods, not twice one interval."""
    t = tgrid(8001)
    ph = (t / 0.03) % 1.0
    saw = np.where(ph < 1 / 6, ph * 6, (1 - ph) / (5 / 6)) * 3.0 - 1.5
    m = metrics_of(95.0 + saw, 95.0)
    assert m[0, "limit_cycle"] == 1.0
    assert m[0, "osc_period_s"] == pytest.approx(0.03, abs=2 * T)


def test_a_load_step_that_starts_on_a_ripple_peak_is_still_a_load_step():
    """100 uF: the event sample can sit 1.6 % above vref on a ripple peak; the open-circuit rise that
    follows is an overshoot (above vref), not an undershoot of a 'downward step'."""
    n = 4000
    v = np.full(n, 95.0)
    v[2000] = 96.5  # the ripple peak at the event
    v[2001:] = 137.0  # the inductor's energy on the capacitor, no load to take it
    m = metrics_of(v, 95.0, events=[2000 * T])
    assert m[1, "overshoot_pct"] == pytest.approx(100 * 42 / 95)
    assert m[1, "undershoot_pct"] == 0.0 and math.isnan(m[1, "overshoot_step_pct"])


@pytest.mark.parametrize("m", [2, 5, 7, 10])
def test_half_slope_of_a_ramp_is_its_slope_for_odd_and_even_windows(m):
    """The hand-computed oracle: on v = 3 + 2.5 t the halves' means give the slope 2.5 exactly (to
    rounding), whatever the window's parity; the odd window's middle sample is in neither half."""
    from boostnet.metrics import _half_slope

    t = np.arange(m) * 1e-3
    v = np.column_stack([3.0 + 2.5 * t, -1.0 - 4.0 * t])
    np.testing.assert_allclose(_half_slope(t, v), [2.5, -4.0], rtol=1e-9)
