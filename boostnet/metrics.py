"""Closed-loop performance metrics of one run, per scenario segment.

Pure numpy (plus pandas for the table helpers); no configuration system, no
file I/O.

Inputs
------
A *run* is one controller on one scenario, sampled at ``k = 0..n`` with a
uniform sample period ``T`` (``T = (t_s[-1] - t_s[0]) / n``, typically 50 us):
``t_s``, ``vc_v`` (output voltage), ``il_a`` (inductor current), ``s`` (applied
switch state 0/1 for switching controllers, or duty in [0, 1] for PWM
controllers), ``vref_v`` (reference per sample), and ``event_times_s`` (times
where the scenario changes load / reference / input voltage; 0 not included).
Optionally ``agree`` (per sample: did the controller's decision equal the
MPC's at the same state).

Segments
--------
Segment 0 runs from the first sample to the first event, then there is one
segment per event until the next event or the end of the run. Index ranges
are half-open ``[start, stop)``. An event at time ``te`` starts at the first
sample with ``t >= te - T/2`` (nearest sample, ties to the later one).
Events that are non-finite or outside the open interval ``(t_s[0], t_s[-1])``
are ignored; events are sorted, and events that fall on the same sample
collapse into one segment (so segment numbers count distinct start samples).

Definitions (per segment; ``e = v - vref`` per sample)
-----------------------------------------------------
* ``vref_seg``: the segment's reference, i.e. ``vref`` at the segment's last
  sample (last finite one). Band and percentages are relative to
  ``|vref_seg|``.
* band: ``|e| <= band * |vref_seg|`` (``band = 0.02``, i.e. +-2 %).
* steady window: the last ``m = max(1, round(steady_window_s / T))`` samples
  of the segment (``steady_window_s = 10 ms``), or the whole segment if it is
  shorter; its duration is ``m * T``.
* oscillation window: the last ``mo`` samples, ``osc_window_s`` long
  (``evaluate.osc_window_s``, 200 ms) but at most half the segment, and never
  shorter than the steady window: it spans the slowest oscillation a segment
  can show (a 45 ms limit cycle is invisible in 10 ms).
* slow part: the moving average of ``v`` over ``q = round(osc_min_period_s / T)``
  samples (1 ms) inside the oscillation window; it removes the switching ripple
  and measurement-like noise and keeps anything slower.
* swings of the slow part: crossings of its mid-range ``(max + min) / 2`` with a
  hysteresis of a quarter of its peak-to-peak (from below ``mid - pp/4`` to
  above ``mid + pp/4`` or back). With ``n >= 2`` swings at samples
  ``c_1 .. c_n`` the period is ``2 (c_k - c_1) T / (k - 1)`` with ``k`` the
  largest odd count ``<= n`` (whole periods, exact for any periodic wave), and
  ``2 (c_2 - c_1) T`` for ``n = 2`` (exact for a symmetric wave). A window with fewer than two swings shows a trend (or
  nothing); one with two or more has seen an oscillation return.
* step direction: a reference step is segment 0 when its first sample is at
  least ``STEP_MIN`` (1 %) of ``|vref_seg|`` off the reference (a start-up), or a
  later segment whose reference moved by at least that much at its start (a
  ``vref`` step); its direction is ``sgn = sign(vref_seg - v[start])``. Any other
  segment is a load step (``sgn = +1``: above / below the reference), however far
  its first sample lies off (a 100 uF ripple, an unsettled previous segment).

| metric | definition |
|---|---|
| ``settling_time_s`` | ``t[j] - t[start]`` where ``j`` is the first sample from which the output stays inside the band until the segment's end; 0 if inside throughout; NaN if outside at the segment's last sample (never settles). Sample resolution. |
| ``overshoot_pct`` | ``100 * max(0, max(sgn * e)) / |vref_seg|`` over the segment: beyond the reference in the step's direction (a monotone fall 100 -> 95 V has none), relative to the reference. A load step: above the reference. |
| ``overshoot_step_pct`` | the same peak ``/ |vref_seg - v[start]|``: relative to the step, the classical definition (a second-order step response with zeta = 0.3 gives 37.2 %); NaN for a load step. |
| ``undershoot_pct`` | A load step: ``100 * max(0, max(-e)) / |vref_seg|`` over the segment, below the reference. A reference step: ``100 * max(0, max(-sgn * e) - band * |vref_seg|) / |vref_seg|`` over the samples from the first entry into the band onwards (the whole segment if it never enters): against the step's direction, from the band's far edge, so a monotone start-up has none. |
| ``steady_state_error_v`` | ``mean(e)`` over the steady window (signed); NaN if any sample of the window is non-finite (a run that ended diverged). |
| ``ripple_pp_v`` | peak-to-peak over the oscillation window of ``v - slope * t``, where ``slope`` is the window's half-means slope (as ``drift_v_per_s``) if its slow part has fewer than two swings (a trend: the rest of a transient), else 0 (a trend that is one half of a cycle is not removed); NaN if any sample of the window is non-finite. |
| ``drift_v_per_s`` | ``(mean(v) of the steady window's second half - mean(v) of its first half) / (mean(t) of the second - mean(t) of the first)`` (V/s): what is left of the transient, or a slow runaway. Exact for a straight line plus a ripple with whole periods in each half (a least-squares line would tilt on a square wave); NaN as above. |
| ``osc_period_s`` | the period of the slow part's swings where an oscillation is seen: at least two swings and a slow-part peak-to-peak above ``osc_pp_frac * |vref_seg|`` (0.5 %, 0.475 V at 95 V); else NaN. Sustained or decaying. |
| ``limit_cycle`` | 1.0 where an oscillation is seen (as ``osc_period_s``) and sustained: the slow part's peak-to-peak over the window's second half is at least half that over its first half; else 0.0. |
| ``regulates`` | 1.0 where every sample of the oscillation window is finite and inside the band, there is no limit cycle and the segment did not diverge; else 0.0. Per segment; a scenario regulates when all its segments do. |
| ``transient_pct`` | with ``vf`` the mean of ``v`` over the steady window (the segment's own final value): ``100 * max(0, max(v) - max(v[start], vf), min(v[start], vf) - min(v)) / |vref_seg|``: how far the trace leaves the span between its start and its final value. A monotone move to a new resting point (a droop) has none; NaN when ``vf`` is. |
| ``settling_final_s`` | as ``settling_time_s``, to ``vf`` within ``max(final_band * |vref_seg|, ripple_pp_v)`` (``final_band`` = 0.1 %) instead of the band around the reference. |
| ``iae_vs`` | ``sum(|e|) * T`` over the segment's samples (rectangle rule). |
| ``rmse_v`` | ``sqrt(mean(e**2))`` over the segment. |
| ``rise_time_s`` | 10-90 % rise time of the step from ``v0 = v[start]`` to ``vref_seg``: ``t[i90] - t[i10]``, with ``i_p`` the first sample where ``(v - v0) / (vref_seg - v0) >= p``; NaN if ``|vref_seg - v0| < 0.01 * |vref_seg|`` or the 90 % level is never reached. Sample resolution. |
| ``switching_freq_hz`` | ``pwm=False``: number of OFF->ON transitions (``s >= 0.5`` is ON) in the steady window, including a transition into its first sample from the sample before it, divided by ``m * T``. ``pwm=True``: number of samples (PWM periods) in the steady window with ``0 < duty < 1`` (each has one turn-on) divided by ``m * T``. |
| ``peak_il_a`` | ``max(il)`` over the segment. |
| ``duty_mean`` | ``mean(s)`` over the steady window (share of time ON / mean duty). |
| ``mpc_agreement`` | ``mean(agree)`` over the segment; only reported when ``agree`` is given. |
| ``diverged`` | 1.0 if any ``v`` or ``il`` sample in the segment is non-finite or ``|v| > diverge_v`` (default 1000 V), else 0.0. |

Robustness: samples where a quantity is non-finite (NaN/inf) are left out of
that metric (they count as *outside* the band for settling / undershoot);
a metric with no usable samples is NaN. The functions never raise on
non-finite data and emit no numpy warnings; they raise ``ValueError`` only for
malformed inputs (shapes, fewer than two samples, non-increasing time).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

#: A segment is a reference step when its start is at least this share of Vref off the reference
#: (else a load step): the rise time, the step-relative overshoot and the step's direction need one.
STEP_MIN = 0.01

__all__ = [
    "METRICS",
    "RESULT_COLUMNS",
    "batch_metrics",
    "result_metrics",
    "run_metrics",
    "sample_period",
    "segment_bounds",
]

#: Metric names in the order they are reported.
METRICS: tuple[str, ...] = (
    "settling_time_s",
    "overshoot_pct",
    "overshoot_step_pct",
    "undershoot_pct",
    "steady_state_error_v",
    "ripple_pp_v",
    "drift_v_per_s",
    "iae_vs",
    "rmse_v",
    "rise_time_s",
    "switching_freq_hz",
    "peak_il_a",
    "duty_mean",
    "mpc_agreement",
    "diverged",
    "transient_pct",
    "settling_final_s",
    "osc_period_s",
    "limit_cycle",
    "regulates",
)

#: Columns of :func:`result_metrics` (the evaluate stage's ``metrics.parquet``).
RESULT_COLUMNS: tuple[str, ...] = ("controller", "scenario", "segment", "metric", "value")


# ---------------------------------------------------------------------------
# segments
# ---------------------------------------------------------------------------


def _time_vector(t_s) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t_s must be 1-D, got shape {t.shape}")
    if t.size < 2:
        raise ValueError("need at least two samples")
    return t


def sample_period(t_s) -> float:
    """Uniform sample period ``T = (t_s[-1] - t_s[0]) / n``."""
    t = _time_vector(t_s)
    T = (t[-1] - t[0]) / (t.size - 1)
    if not (np.isfinite(T) and T > 0):
        raise ValueError("t_s must be finite and increasing")
    return float(T)


def segment_bounds(t_s, event_times_s: Iterable[float] | None) -> list[tuple[int, int]]:
    """Half-open sample ranges ``[start, stop)`` of the scenario segments.

    Segment 0 starts at sample 0; each event ``te`` starts a segment at the
    first sample with ``t >= te - T/2``. Events that are non-finite or outside
    ``(t_s[0], t_s[-1])`` are ignored; events mapping to the same sample are
    merged. Segments cover all samples without gaps.
    """
    t = _time_vector(t_s)
    T = sample_period(t)
    n = t.size
    ev = np.asarray([] if event_times_s is None else list(event_times_s), dtype=float).ravel()
    ev = ev[np.isfinite(ev)]
    ev = ev[(ev > t[0]) & (ev < t[-1])]
    starts = np.searchsorted(t, np.sort(ev) - T / 2.0, side="left")
    starts = np.unique(np.concatenate([[0], starts]).astype(np.int64))
    starts = starts[(starts >= 0) & (starts < n)]
    stops = np.append(starts[1:], n)
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


# ---------------------------------------------------------------------------
# masked reductions along axis 0 (no warnings, NaN when nothing is valid)
# ---------------------------------------------------------------------------


def _mmax(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    out = np.where(m, x, -np.inf).max(axis=0)
    return np.where(m.any(axis=0), out, np.nan)


def _mmin(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    out = np.where(m, x, np.inf).min(axis=0)
    return np.where(m.any(axis=0), out, np.nan)


def _msum(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    out = np.where(m, x, 0.0).sum(axis=0)
    return np.where(m.any(axis=0), out, np.nan)


def _mmean(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    cnt = m.sum(axis=0)
    out = np.where(m, x, 0.0).sum(axis=0) / np.maximum(cnt, 1)
    return np.where(cnt > 0, out, np.nan)


def _first_true(c: np.ndarray) -> np.ndarray:
    """Index of the first True along axis 0 (0 where none)."""
    return np.argmax(c, axis=0)


def _last_true(c: np.ndarray) -> np.ndarray:
    """Index of the last True along axis 0 (L-1 where none)."""
    return c.shape[0] - 1 - np.argmax(c[::-1], axis=0)


def _half_slope(tw: np.ndarray, vw: np.ndarray) -> np.ndarray:
    """Slope between the means of the window's two halves (zeros for a one-sample window)."""
    mw = tw.size
    h = mw // 2
    if h < 1:
        return np.zeros(vw.shape[1])
    dt = tw[mw - h :].mean() - tw[:h].mean()
    return (vw[mw - h :].mean(axis=0) - vw[:h].mean(axis=0)) / dt


def _swings(vw: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """(number of swings, period) of each column: a swing is a crossing of the window's mid-range
    ``(max + min) / 2`` with hysteresis of a quarter of the peak-to-peak (from below ``mid - pp/4``
    to above ``mid + pp/4`` or back); period ``2 (t_k - t_1) / (k - 1)`` over whole periods (``k``
    the largest odd count <= n; ``k = 2`` for two swings, exact for a symmetric wave); NaN with
    fewer than two."""
    mw, B = vw.shape
    if mw < 2:
        return np.zeros(B, dtype=np.int64), np.full(B, np.nan)
    hi, lo = vw.max(axis=0), vw.min(axis=0)
    mid, h = (hi + lo) / 2.0, (hi - lo) / 4.0
    state = np.where(vw >= mid + h, 1, np.where(vw <= mid - h, -1, 0)).astype(np.int8)
    idx = np.where(state != 0, np.arange(mw)[:, None], 0)
    np.maximum.accumulate(idx, axis=0, out=idx)
    filled = np.take_along_axis(state, idx, axis=0)
    sw = (filled[1:] != filled[:-1]) & (filled[:-1] != 0) & (filled[1:] != 0) & (h > 0)
    n = sw.sum(axis=0)
    # whole periods where there are: up to the last swing in the first one's direction (an odd count)
    k = np.where(n >= 3, n - 1 + n % 2, n)
    upto = np.argmax(np.cumsum(sw, axis=0) >= np.maximum(k, 1)[None, :], axis=0)
    span = (upto - _first_true(sw)).astype(float) * T
    period = np.where(n >= 2, 2.0 * span / np.maximum(k - 1, 1), np.nan)
    return n, period


# ---------------------------------------------------------------------------
# core: all runs at once, shape (n+1, B)
# ---------------------------------------------------------------------------


def _as_2d(x, n: int, B: int, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        a = np.full((n, 1), float(a))
    elif a.ndim == 1:
        if a.shape[0] != n:
            raise ValueError(f"{name} has {a.shape[0]} samples, t_s has {n}")
        a = a[:, None]
    elif a.ndim == 2:
        if a.shape[0] != n or a.shape[1] not in (1, B):
            raise ValueError(f"{name} has shape {a.shape}, expected ({n}, {B})")
    else:
        raise ValueError(f"{name} must be 1-D or 2-D, got shape {a.shape}")
    return np.broadcast_to(a, (n, B))


def _segment_metrics(
    t: np.ndarray,
    T: float,
    a: int,
    b: int,
    V: np.ndarray,
    IL: np.ndarray,
    S: np.ndarray,
    R: np.ndarray,
    AG: np.ndarray | None,
    *,
    pwm: bool,
    band: float,
    steady_window_s: float,
    diverge_v: float,
    osc_window_s: float,
    osc_pp_frac: float,
    osc_min_period_s: float,
    final_band: float,
) -> dict[str, np.ndarray]:
    L = b - a
    B = V.shape[1]
    cols = np.arange(B)
    tt = t[a:b] - t[a]
    v, r, il, s = V[a:b], R[a:b], IL[a:b], S[a:b]

    fv = np.isfinite(v)
    fil = np.isfinite(il)
    fr = np.isfinite(r)
    vref = np.where(fr.any(axis=0), r[_last_true(fr), cols], np.nan)
    scale = np.abs(vref)

    e = v - r
    fe = np.isfinite(e)
    inside = fe & (np.abs(e) <= band * scale)

    out: dict[str, np.ndarray] = {}

    # settling time
    outside = ~inside
    j = np.where(outside.any(axis=0), _last_true(outside) + 1, 0)
    out["settling_time_s"] = np.where(inside[-1], tt[np.minimum(j, L - 1)], np.nan)

    # overshoot / undershoot in the direction of the step: a reference step (the start-up: v[0] at
    # least STEP_MIN of vref off it; a later segment: the reference itself moved by that much at its
    # start) has the direction sign(vref - v[start]); a load step has none: above / below vref
    step = np.abs(vref - v[0])
    moved = step if a == 0 else np.abs(vref - R[a - 1])
    is_step = np.isfinite(step) & np.isfinite(moved) & (moved >= STEP_MIN * scale) & (step > 0)
    sgn = np.where(is_step, np.sign(vref - v[0]), 1.0)
    ed = e * sgn  # > 0: beyond the reference in the step's direction
    peak = np.maximum(0.0, _mmax(ed, fe))
    out["overshoot_pct"] = 100.0 * peak / scale
    out["overshoot_step_pct"] = np.where(is_step, 100.0 * peak / np.where(step > 0, step, 1.0), np.nan)
    f = np.where(~is_step | ~inside.any(axis=0), 0, _first_true(inside))
    after = np.arange(L)[:, None] >= f[None, :]
    under = _mmax(-ed, fe & after) - np.where(is_step, band * scale, 0.0)  # a step: from the band edge
    out["undershoot_pct"] = 100.0 * np.maximum(0.0, under) / scale

    # steady window: a non-finite sample there (the run ended diverged) makes its metrics NaN
    m = int(round(steady_window_s / T)) if np.isfinite(steady_window_s) else L
    m = min(max(m, 1), L)
    w = slice(L - m, L)
    whole = fe[w].all(axis=0) & fv[w].all(axis=0)
    out["steady_state_error_v"] = np.where(whole, _mmean(e[w], fe[w]), np.nan)
    tw = tt[w]
    vw = np.where(fv[w], v[w], 0.0)
    out["drift_v_per_s"] = np.where(whole, _half_slope(tw, vw), np.nan)

    # oscillation window: the last mo samples, osc_window_s long but at most half the segment
    # (never shorter than the steady window): it spans the slowest oscillation the segment can show
    mo = int(round(osc_window_s / T)) if np.isfinite(osc_window_s) else L
    mo = min(max(min(mo, L // 2), m), L)
    wo = slice(L - mo, L)
    whole_o = fe[wo].all(axis=0) & fv[wo].all(axis=0)
    to = tt[wo]
    vo = np.where(fv[wo], v[wo], 0.0)
    # the slow part: a moving average over osc_min_period_s removes the switching ripple and noise
    q = min(max(int(round(osc_min_period_s / T)), 1), mo)
    cs = np.cumsum(np.vstack([np.zeros((1, B)), vo]), axis=0)
    slow = (cs[q:] - cs[:-q]) / q
    n_swing, period = _swings(slow, T)
    slow_pp = slow.max(axis=0) - slow.min(axis=0)
    # ripple: peak-to-peak around the trend, where the window shows a trend (at most one swing
    # of its slow part through the mid-range); with a return swing it is (part of) a cycle and no
    # trend is removed
    slope_o = np.where(n_swing >= 2, 0.0, _half_slope(to, vo))
    resid = vo - np.outer(to, slope_o)
    ripple = resid.max(axis=0) - resid.min(axis=0)
    out["ripple_pp_v"] = np.where(whole_o, ripple, np.nan)
    seen = whole_o & (slow_pp > osc_pp_frac * scale) & (n_swing >= 2)
    out["osc_period_s"] = np.where(seen, period, np.nan)
    # sustained: the slow part's second half swings at least half as far as its first half
    hs = slow.shape[0] // 2
    pp1 = slow[:hs].max(axis=0, initial=-np.inf) - slow[:hs].min(axis=0, initial=np.inf)
    pp2 = slow[hs:].max(axis=0) - slow[hs:].min(axis=0)
    cycle = seen & (pp2 >= 0.5 * pp1)
    out["limit_cycle"] = cycle.astype(float)

    # transient against the segment's own final value vf (the steady window's mean): how far the
    # trace leaves the span between its start and vf (a monotone move to a new resting point: 0)
    vf = np.where(whole, _mmean(v[w], fv[w]), np.nan)
    hi_ = np.maximum(v[0], vf)
    lo_ = np.minimum(v[0], vf)
    beyond = np.maximum(_mmax(v, fv) - hi_, lo_ - _mmin(v, fv))
    out["transient_pct"] = np.where(np.isfinite(vf), 100.0 * np.maximum(0.0, beyond) / scale, np.nan)
    # settling to vf within its own ripple (at least final_band of vref)
    tolf = np.maximum(final_band * scale, np.where(np.isfinite(ripple), ripple, 0.0))
    near = fv & (np.abs(v - vf) <= tolf)
    jf = np.where((~near).any(axis=0), _last_true(~near) + 1, 0)
    out["settling_final_s"] = np.where(np.isfinite(vf) & near[-1], tt[np.minimum(jf, L - 1)], np.nan)

    # integral errors
    out["iae_vs"] = _msum(np.abs(e), fe) * T
    out["rmse_v"] = np.sqrt(_mmean(e * e, fe))

    # 10-90 % rise time
    v0 = v[0]
    d = vref - v0
    ok = np.isfinite(d) & (np.abs(d) >= STEP_MIN * scale) & (d != 0)
    y = (v - v0) / np.where(ok, d, 1.0)
    c10 = y >= 0.1
    c90 = y >= 0.9
    ok &= c90.any(axis=0)
    out["rise_time_s"] = np.where(ok, tt[_first_true(c90)] - tt[_first_true(c10)], np.nan)

    # switching frequency and duty over the steady window
    duration = m * T
    sw = s[w]
    if pwm:
        count = ((sw > 0.0) & (sw < 1.0)).sum(axis=0)
    else:
        g0 = max(a + L - m - 1, 0)  # include the sample before the window
        on = S[g0:b] >= 0.5
        count = (on[1:] & ~on[:-1]).sum(axis=0)
    out["switching_freq_hz"] = count / duration
    out["peak_il_a"] = _mmax(il, fil)
    out["duty_mean"] = _mmean(sw, np.isfinite(sw))

    if AG is not None:
        ag = AG[a:b]
        out["mpc_agreement"] = _mmean(ag, np.isfinite(ag))

    bad = ~fv | ~fil | (np.abs(np.where(fv, v, 0.0)) > diverge_v)
    out["diverged"] = bad.any(axis=0).astype(float)
    out["regulates"] = (whole_o & inside[wo].all(axis=0) & ~cycle & ~bad.any(axis=0)).astype(float)

    return {k: np.asarray(out[k], dtype=float) for k in METRICS if k in out}


def _compute(
    t_s,
    vc_v,
    il_a,
    s,
    vref_v,
    event_times_s,
    *,
    pwm: bool,
    agree,
    band: float,
    steady_window_s: float,
    diverge_v: float,
    osc_window_s: float,
    osc_pp_frac: float,
    osc_min_period_s: float,
    final_band: float,
    batch: bool,
) -> tuple[list[str], np.ndarray]:
    """Return metric names and values of shape (n_segments, n_metrics, B)."""
    t = _time_vector(t_s)
    T = sample_period(t)
    n = t.size
    vc = np.asarray(vc_v, dtype=float)
    if batch:
        if vc.ndim != 2:
            raise ValueError(f"vc_v must be 2-D (n+1, B) for batch_metrics, got {vc.shape}")
        B = vc.shape[1]
    else:
        if vc.ndim != 1:
            raise ValueError(f"vc_v must be 1-D for run_metrics, got {vc.shape}")
        B = 1
    V = _as_2d(vc, n, B, "vc_v")
    IL = _as_2d(il_a, n, B, "il_a")
    S = _as_2d(s, n, B, "s")
    R = _as_2d(vref_v, n, B, "vref_v")
    AG = None if agree is None else _as_2d(agree, n, B, "agree")

    bounds = segment_bounds(t, event_times_s)
    names = [k for k in METRICS if AG is not None or k != "mpc_agreement"]
    vals = np.empty((len(bounds), len(names), B))
    with np.errstate(all="ignore"):
        for i, (a, b) in enumerate(bounds):
            seg = _segment_metrics(
                t,
                T,
                a,
                b,
                V,
                IL,
                S,
                R,
                AG,
                pwm=pwm,
                band=band,
                steady_window_s=steady_window_s,
                diverge_v=diverge_v,
                osc_window_s=osc_window_s,
                osc_pp_frac=osc_pp_frac,
                osc_min_period_s=osc_min_period_s,
                final_band=final_band,
            )
            for k, name in enumerate(names):
                vals[i, k] = seg[name]
    return names, vals


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------


def run_metrics(
    t_s,
    vc_v,
    il_a,
    s,
    vref_v,
    event_times_s: Sequence[float] | None,
    *,
    pwm: bool = False,
    agree=None,
    band: float = 0.02,
    steady_window_s: float = 0.01,
    diverge_v: float = 1000.0,
    osc_window_s: float = 0.2,
    osc_pp_frac: float = 0.005,
    osc_min_period_s: float = 1e-3,
    final_band: float = 0.001,
) -> list[dict]:
    """Metrics of one run as long-form rows ``{"segment", "metric", "value"}``.

    ``vc_v``, ``il_a``, ``s``, ``vref_v`` (and ``agree``) are 1-D arrays of
    the same length as ``t_s`` (``vref_v`` may also be a scalar). See the
    module docstring for the definitions.
    """
    names, vals = _compute(
        t_s,
        vc_v,
        il_a,
        s,
        vref_v,
        event_times_s,
        pwm=pwm,
        agree=agree,
        band=band,
        steady_window_s=steady_window_s,
        diverge_v=diverge_v,
        osc_window_s=osc_window_s,
        osc_pp_frac=osc_pp_frac,
        osc_min_period_s=osc_min_period_s,
        final_band=final_band,
        batch=False,
    )
    return [
        {"segment": i, "metric": name, "value": float(vals[i, k, 0])}
        for i in range(vals.shape[0])
        for k, name in enumerate(names)
    ]


def batch_metrics(
    t_s, vc_v, il_a, s, vref_v, event_times_s: Sequence[float] | None, **options
) -> pd.DataFrame:
    """Metrics of B runs sharing ``t_s`` and the event times.

    ``vc_v`` has shape ``(n+1, B)``; ``il_a``, ``s``, ``vref_v``, ``agree``
    have shape ``(n+1, B)`` or ``(n+1,)`` (shared by all runs); ``options``
    are the keyword arguments of :func:`run_metrics` (``pwm``, ``agree``,
    ``band``, ``steady_window_s``, ``diverge_v``, ``osc_window_s``, ...). Returns a DataFrame with
    columns run, segment, metric, value (run-major order; for each run the
    rows equal :func:`run_metrics` of that column).
    """
    options = {**run_metrics.__kwdefaults__, **options}  # run_metrics's defaults, one place
    names, vals = _compute(t_s, vc_v, il_a, s, vref_v, event_times_s, **options, batch=True)
    n_seg, n_met, B = vals.shape
    return pd.DataFrame(
        {
            "run": np.repeat(np.arange(B, dtype=np.int64), n_seg * n_met),
            "segment": np.tile(np.repeat(np.arange(n_seg, dtype=np.int64), n_met), B),
            "metric": np.tile(np.asarray(names, dtype=object), B * n_seg),
            "value": vals.transpose(2, 0, 1).ravel(),
        }
    )


def _scenario_rows(
    res, b: int, *, agree_until_diverged: bool, failed_to_boost: bool, segment_vref: bool, **options
) -> list[dict]:
    sc = res.scenarios[b]
    n = res.samples(b)
    t, vc, vref = res.t_s[:n], res.vc_v[:n, b], res.vref_v[:n, b]
    agree = res.agree[:n, b] if res.agree is not None else None
    if agree_until_diverged and agree is not None:
        agree = agree.astype(float)
        if res.diverged[b]:
            agree = np.where(np.isfinite(vc), agree, np.nan)
    events = sc.event_times()
    rows = run_metrics(t, vc, res.il_a[:n, b], res.s[:n, b], vref, events, agree=agree, **options)
    if failed_to_boost:
        # Boosting failure (eq. (6) as printed): segment 0 ends below Vin + 1 V (or diverged).
        seg0 = {r["metric"]: r["value"] for r in rows if r["segment"] == 0}
        k_end = round(events[0] / res.t_s[1]) if events else n
        v_ss = vref[k_end - 1] + seg0["steady_state_error_v"]
        rows.append(
            {"segment": 0, "metric": "failed_to_boost", "value": float(not v_ss > sc.vin_v.value[0] + 1.0)}
        )
    if sc.zip_load or sc.source is not None:
        # DC-microgrid scenarios: the stability verdict's inputs (the cut-outs: whole run, segment 0).
        cuts = 0 if res.load_cuts is None else int(res.load_cuts[b])
        cut_at = np.nan if res.load_cut_at_s is None else float(res.load_cut_at_s[b])
        rows += [
            {"segment": 0, "metric": "load_cuts", "value": float(cuts)},
            {"segment": 0, "metric": "load_cut_at_s", "value": cut_at},
        ]
        for g, (a, z) in enumerate(segment_bounds(t, events)):
            seg = vc[a:z]
            low = float(np.nanmin(seg)) if np.isfinite(seg).any() else np.nan
            rows.append({"segment": g, "metric": "v_min_v", "value": low})
    if segment_vref:
        rows += [
            {"segment": g, "metric": "vref_v", "value": float(sc.vref_v.at(t[a]))}
            for g, (a, _) in enumerate(segment_bounds(t, events))
        ]
    return rows


def result_metrics(
    res,
    b: int | None = None,
    *,
    pwm: bool = False,
    band: float = 0.02,
    steady_window_s: float = 0.01,
    diverge_v: float = 1000.0,
    osc_window_s: float = 0.2,
    controller: str | None = None,
    agree_until_diverged: bool = False,
    failed_to_boost: bool = False,
    segment_vref: bool = False,
) -> pd.DataFrame:
    """:func:`run_metrics` of every scenario of a batched run (or of scenario ``b`` only), long form.

    ``res`` is a :class:`boostnet.simulation.RunResult` recorded with full traces; each scenario is
    measured on its own samples (``0..n_steps[b]``) and events, with ``mpc_agreement`` from the
    run's shadow controller when it had one. Returns the columns of :data:`RESULT_COLUMNS`
    (controller, scenario, segment, metric, value), scenario-major, each scenario's rows in the
    order of :func:`run_metrics`, then its extra rows:

    * ``failed_to_boost`` (segment 0): 1.0 where segment 0 ends below Vin + 1 V: its last sample's
      reference plus its ``steady_state_error_v`` is not above the scenario's initial input
      voltage + 1 V (NaN, i.e. diverged, counts as failed); else 0.0.
    * ``segment_vref``: one ``vref_v`` row per segment, the reference at the segment's first sample.
    * DC-microgrid scenarios (a constant-current or constant-power load part, or a ``source:``), on
      segment 0 for the whole run: ``load_cuts`` (how often the load's I/P part cut out below
      ``load_cutout_v``) and ``load_cut_at_s`` (the first time, NaN: never); and per segment
      ``v_min_v``, the segment's lowest capacitor voltage.

    ``controller`` names the rows (default: the run's controller). ``agree_until_diverged``: in a
    diverged scenario, ``mpc_agreement`` counts only the samples before the divergence (where the
    traces are finite); by default it counts every sample of the scenario.
    """
    cols = range(len(res.scenarios)) if b is None else [b]
    name = res.controller if controller is None else controller
    frames = [
        pd.DataFrame(
            _scenario_rows(
                res,
                j,
                pwm=pwm,
                band=band,
                steady_window_s=steady_window_s,
                diverge_v=diverge_v,
                osc_window_s=osc_window_s,
                agree_until_diverged=agree_until_diverged,
                failed_to_boost=failed_to_boost,
                segment_vref=segment_vref,
            )
        ).assign(controller=name, scenario=res.scenarios[j].name)
        for j in cols
    ]
    return pd.concat(frames, ignore_index=True)[list(RESULT_COLUMNS)]
