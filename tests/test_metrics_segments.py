"""Closed-loop metrics on segments longer than the steady window, against plain-Python oracles
written from the definitions in boostnet/metrics.py's docstring (issue #21: the agreement test's
segments were exactly as long as the steady window, so "agreement over the window only" passed).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from boostnet.metrics import batch_metrics, run_metrics

T = 50e-6
WINDOW = 200  # steady_window_s = 10 ms at T = 50 us
OSC_WINDOW = 4000  # osc_window_s = 200 ms


def as_dict(rows):
    return {(r["segment"], r["metric"]): r["value"] for r in rows}


def bounds(n, starts):
    edges = [0] + list(starts) + [n]
    return list(itertools.pairwise(edges))


def oracle(t, v, il, s, vref, agree, a, b):
    """The documented definitions, one segment [a, b), in plain Python (finite data)."""
    seg = range(a, b)
    m = min(WINDOW, b - a)
    win = range(b - m, b)
    r = vref[b - 1]
    e = [v[k] - vref[k] for k in seg]
    inside = [abs(x) <= 0.02 * abs(r) for x in e]
    if not inside[-1]:
        settle = math.nan
    else:
        j = len(inside) - 1
        while j > 0 and inside[j - 1]:
            j -= 1
        settle = t[a + j] - t[a]
    on = [s[k] >= 0.5 for k in range(max(b - m - 1, 0), b)]
    turn_ons = sum(1 for x, y in itertools.pairwise(on) if y and not x)
    h = m // 2
    first, second = list(win)[:h], list(win)[m - h :]
    drift = (sum(v[k] for k in second) / h - sum(v[k] for k in first) / h) / (
        sum(t[k] for k in second) / h - sum(t[k] for k in first) / h
    )
    # issue 28: ripple, period and the limit-cycle flag over the oscillation window (100 ms, at
    # most half the segment, at least the steady window), the trend removed only without a swing
    mo = max(min(OSC_WINDOW, (b - a) // 2), m)
    owin = list(range(b - mo, b))
    q = 20  # osc_min_period_s = 1 ms: the slow part is the 20-sample moving average
    slow = [sum(v[k - q + 1 : k + 1]) / q for k in owin[q - 1 :]]
    hi, lo = max(slow), min(slow)
    mid, hy = (hi + lo) / 2, (hi - lo) / 4
    state, swings = 0, []
    for i, x in enumerate(slow):
        new = 1 if x >= mid + hy else (-1 if x <= mid - hy else state)
        if state and new != state:
            swings.append(i)
        state = new
    h2 = mo // 2
    o1, o2 = owin[:h2], owin[mo - h2 :]
    slope = (sum(v[k] for k in o2) / h2 - sum(v[k] for k in o1) / h2) / (
        sum(t[k] for k in o2) / h2 - sum(t[k] for k in o1) / h2
    )
    if len(swings) >= 2:
        slope = 0.0
    detrended = [v[k] - slope * (t[k] - t[a]) for k in owin]
    ripple = max(detrended) - min(detrended)
    seen = (hi - lo) > 0.005 * abs(r) and len(swings) >= 2
    k = len(swings) if len(swings) % 2 or len(swings) == 2 else len(swings) - 1
    period = 2 * (swings[k - 1] - swings[0]) * T / (k - 1) if seen else math.nan
    half = len(slow) // 2
    cycle = seen and max(slow[half:]) - min(slow[half:]) >= 0.5 * (max(slow[:half]) - min(slow[:half]))
    # direction of the step: a reference step when the reference moved by >= 1 % at the segment's
    # start (segment 0: when v starts >= 1 % off it)
    moved = abs(r - v[a]) if a == 0 else abs(r - vref[a - 1])
    sgn = -1.0 if moved >= 0.01 * abs(r) and r < v[a] else 1.0
    vf = sum(v[k] for k in win) / m
    beyond = max(max(v[k] for k in seg) - max(v[a], vf), min(v[a], vf) - min(v[k] for k in seg))
    tolf = max(0.001 * abs(r), ripple)
    near = [abs(v[k] - vf) <= tolf for k in seg]
    j = len(near)
    while j > 0 and near[j - 1]:
        j -= 1
    return {
        "settling_time_s": settle,
        "overshoot_pct": 100.0 * max(0.0, max(sgn * x for x in e)) / abs(r),
        "ripple_pp_v": ripple,
        "osc_period_s": period,
        "limit_cycle": float(cycle),
        "regulates": float(all(abs(v[k] - vref[k]) <= 0.02 * abs(r) for k in owin) and not cycle),
        "transient_pct": 100.0 * max(0.0, beyond) / abs(r),
        "settling_final_s": (t[a + j] - t[a]) if near[-1] else math.nan,
        "steady_state_error_v": sum(v[k] - vref[k] for k in win) / m,
        "drift_v_per_s": drift,
        "iae_vs": sum(abs(x) for x in e) * T,
        "rmse_v": math.sqrt(sum(x * x for x in e) / len(e)),
        "switching_freq_hz": turn_ons / (m * T),
        "peak_il_a": max(il[k] for k in seg),
        "duty_mean": sum(s[k] for k in win) / m,
        "mpc_agreement": (
            sum(agree[k] for k in seg if not math.isnan(agree[k]))
            / sum(1 for k in seg if not math.isnan(agree[k]))
        ),
    }


def long_run(seed=0, n=2600):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    starts = [1000, 1700, 2450]  # segments of 1000, 700, 750 and 150 samples (the last < window)
    vref = np.where(t < 1700 * T, 95.0, 90.0)
    k = np.arange(n)
    v = vref + 3.0 * np.exp(-k / 300.0) * np.cos(k / 40.0) + rng.normal(0, 0.2, n)
    for st in starts:  # a decaying transient after each event: every segment settles later than 0
        v += np.where(k >= st, 2.5 * np.exp(-(k - st) / 150.0) * np.cos((k - st) / 30.0), 0.0)
    il = 10.0 + 5 * rng.uniform(size=n)
    il[1200] = 80.0  # the current peak lies outside every steady window
    s = (rng.uniform(size=n) < np.where(np.arange(n) % 1000 < 500, 0.2, 0.6)).astype(float)
    agree = np.ones(n)
    agree[:600] = 0.0  # disagreement early in segment 0, long before its window
    agree[1000:1200] = 0.0  # ... and at the start of segment 1
    agree[1750] = np.nan  # not recorded: left out of the mean
    agree[1800:1900] = 0.0
    return t, v, il, s, vref, agree, starts


def test_metrics_on_long_segments_equal_the_definitions():
    t, v, il, s, vref, agree, starts = long_run()
    m = as_dict(run_metrics(t, v, il, s, vref, [k * T for k in starts], agree=agree))
    for g, (a, b) in enumerate(bounds(t.size, starts)):
        want = oracle(t, v, il, s, vref, agree, a, b)
        for key, x in want.items():
            got = m[(g, key)]
            # drift and ripple divide or subtract nearly equal sums: rounding of another summation order
            rel = 1e-9 if key in ("drift_v_per_s", "ripple_pp_v", "transient_pct") else 1e-12
            assert (math.isnan(x) and math.isnan(got)) or got == pytest.approx(x, rel=rel, abs=1e-12), (
                g,
                key,
                got,
                x,
            )


def test_agreement_is_over_the_whole_segment():
    """Segment 0: 1000 samples, 600 of them disagreeing, all before the 200-sample steady window."""
    t, v, il, s, vref, agree, starts = long_run()
    m = as_dict(run_metrics(t, v, il, s, vref, [k * T for k in starts], agree=agree))
    assert m[(0, "mpc_agreement")] == pytest.approx(0.4)
    assert m[(1, "mpc_agreement")] == pytest.approx(500 / 700)
    assert m[(2, "mpc_agreement")] == pytest.approx(649 / 749)  # one NaN left out
    assert m[(3, "mpc_agreement")] == 1.0
    # the steady window alone would say 1.0 for segments 0 and 1
    assert agree[1000 - WINDOW : 1000].mean() == 1.0 and agree[1700 - WINDOW : 1700].mean() == 1.0


def test_batch_agreement_over_long_segments():
    runs = [long_run(seed) for seed in (1, 2, 3)]
    t, _, _, _, vref, _, starts = runs[0]
    V = np.column_stack([r[1] for r in runs])
    IL = np.column_stack([r[2] for r in runs])
    S = np.column_stack([r[3] for r in runs])
    AG = np.column_stack([r[5] for r in runs])
    AG[:, 1] = 1.0
    AG[2000:2450, 2] = 0.0  # segment 2 of run 2: 450 of 750 disagree, before its window
    df = batch_metrics(t, V, IL, S, vref, [k * T for k in starts], agree=AG)
    ag = df[df.metric == "mpc_agreement"].set_index(["run", "segment"])["value"]
    for run in range(3):
        for g, (a, b) in enumerate(bounds(t.size, starts)):
            col = AG[a:b, run]
            assert ag[(run, g)] == pytest.approx(np.nanmean(col)), (run, g)
    assert ag[(1, 0)] == 1.0 and ag[(2, 2)] == pytest.approx(199 / 749)
