"""Reproducible tuning of the cascaded PI (:class:`boostnet.controllers.pi.PICascade`).

Procedure (deterministic given ``seed``; ``python -m boostnet.pipeline.tune`` prints the config
block for conf/controllers/default.yaml):

1. **Analytic start** (:func:`analytic_design`) from the controller's plant model, at the worst
   operating point of the scenarios (highest Vref, lowest Vin, heaviest load R, i.e. the lowest
   right-half-plane zero):

   * inner current loop: with the feed-forward d_ff = 1 - Vin/v the duty correction drives the
     current through ~ v / (L s), so a crossover w_i = 2 pi fs / 20 needs kp_i = w_i L / Vref;
     the PI zero sits a decade below, ki_i = kp_i w_i / 10;
   * outer voltage loop: the inner loop is ~1 there, and the current reference drives the output
     through G(s) = (Vin / Vref) (1 - s / w_z) / (C s + 2 / R), w_z = R (Vin / Vref)^2 / L (the
     boost converter is non-minimum phase). Crossover w_v = min(w_i / 10, w_z / 5);
     kp_v = |C j w_v + 2 / R| Vref / Vin, capped at half the inverse of G's high-frequency gain
     L Vref / (R Vin C); ki_v = kp_v w_v / 10 (or what the cap leaves to the integral term).
     On the paper plant (100 mF): kp_v = 14.74 A/V, ki_v = 160.1 A/(V s), kp_i = 0.6614 1/A,
     ki_i = 415.6 1/(A s).

2. **Batched random search**: round r draws ``n_candidates[r]`` gain sets log-uniformly within
   +-``spans_dec[r]`` decades of the best point so far (round 0: around the analytic start,
   which is always candidate 0), with one ``numpy.random.default_rng(seed)`` for all draws;
   defaults: 256, 128, 128 candidates within 1, 0.35, 0.12 decades. kp_i is capped at
   :func:`kp_i_limit` (sampled current-loop pole >= 0.5, 12 dB gain margin). All candidates x
   scenarios of a round run as ONE simulation batch (B = candidates x scenarios; the controller's
   gains are arrays of shape (B,)), without traces: a metering wrapper (:class:`_Meter`)
   accumulates the cost terms on the fly.

3. **Cost** on *tuning windows* of the scenarios (:func:`tuning_window`: the start-up is cut to
   ``startup_s`` = 0.2 s, gaps between events to ``gap_s`` = 0.1 s, the last segment to
   ``tail_s`` = 0.15 s, keeping every event). Per segment (the segments of
   :mod:`boostnet.metrics`: start-up, then one per event)

       ITAE_seg = sum_k (t_k - t_seg) |v_k - Vref_k| T                 [V s^2]

   normalised by the analytic start's ITAE of the same segment (so a load step counts as much
   as the start-up, whose current-limited ramp no gain can shorten) and averaged over all
   segments of all scenarios (the analytic start scores 1), plus penalties:
   ``w_overshoot`` (1) per percentage point of overshoot above ``overshoot_pct`` (2 %),
   ``w_unsettled`` (10) per segment that ends outside the 2 % band (the metrics module's
   definition of not settling), ``w_diverged`` (100) for a run that leaves the simulator's
   valid range, and ``w_margin`` (0.1) per degree of outer-loop phase margin below
   ``pm_min_deg`` (45 deg) in the averaged small-signal model
   (:func:`outer_phase_margin_deg`). Without the margin term ITAE alone drives the integral gain
   up towards ringing (37 deg at 10 ohm with these defaults, 17 deg with wider spans); with it
   the optimum sits on the 45 deg bound.

4. The best gains are rounded to 4 significant digits (what the config ships), their cost is
   re-evaluated, and they are **verified** on the full scenarios with traces and
   :func:`boostnet.metrics.result_metrics` (settling time, overshoot, steady-state error).

Paper plant, defaults: ~15 s on 2 otherwise idle cores (25-40 s when they are shared).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .controllers.base import ControlContext, Controller
from .controllers.pi import PICascade
from .metrics import segment_bounds
from .scenario import Scenario, Steps, load_scenario
from .simulation import simulate

GAINS = ("kp_v", "ki_v", "kp_i", "ki_i")


def _round_sig(x: float, sig: int = 4) -> float:
    if x == 0 or not math.isfinite(x):
        return float(x)
    return float(f"{x:.{sig - 1}e}")


def _operating_point(scenarios: list[Scenario]) -> tuple[float, float, float]:
    """(Vref, Vin, R_min): highest reference, lowest input, heaviest finite load of the scenarios."""
    vref = max(max(sc.vref_v.value) for sc in scenarios)
    vin = min(min(sc.vin_v.value) for sc in scenarios)
    loads = [r for sc in scenarios for r in sc.load_ohm.value if math.isfinite(r)]
    r_min = min(loads) if loads else math.inf
    return float(vref), float(vin), float(r_min)


def analytic_design(model: dict, scenarios: list[Scenario]) -> dict:
    """The loop-shaping start of the search (module docstring, step 1)."""
    vref, vin, r_min = _operating_point(scenarios)
    l_h, c_f, fs = float(model["l_h"]), float(model["c_f"]), float(model["fs_hz"])
    w_i = 2.0 * math.pi * fs / 20.0
    kp_i = w_i * l_h / vref
    ki_i = kp_i * w_i / 10.0
    g = 1.0 / r_min if math.isfinite(r_min) else 0.0
    w_z = vin * vin / (l_h * vref * vref * g) if g > 0 else math.inf
    w_v = min(w_i / 10.0, w_z / 5.0)
    # Controller gain magnitude that puts the crossover at w_v ...
    k_bw = math.hypot(c_f * w_v, 2.0 * g) * vref / vin
    # ... but above the RHP zero the plant's gain levels off at |G(inf)| = L Vref g / (Vin C):
    # the proportional gain must stay below half its inverse (gain margin 2) ...
    k_cap = vin * c_f / (2.0 * l_h * vref * g) if g > 0 else math.inf
    kp_v = min(k_bw, k_cap)
    # ... and the integral gain supplies the rest of |C_v(j w_v)| (a PI zero a decade below
    # w_v when the proportional gain alone suffices, the 100 mF case).
    ki_v = w_v * max(kp_v / 10.0, math.sqrt(max(k_bw * k_bw - kp_v * kp_v, 0.0)))
    return {"kp_v": kp_v, "ki_v": ki_v, "kp_i": kp_i, "ki_i": ki_i}


def tuning_window(sc: Scenario, startup_s: float = 0.2, gap_s: float = 0.1, tail_s: float = 0.15) -> Scenario:
    """The scenario with its segments shortened: start-up <= startup_s, gaps <= gap_s, end <= tail_s.

    The sequence of events (reference, load and input steps) is kept, only the time between
    them shrinks; a scenario without events is cut to ``startup_s``.
    """
    events = sc.event_times()
    old = [0.0] + events
    new = [0.0]
    for j, t in enumerate(events):
        new.append(new[-1] + min(t - old[j], startup_s if j == 0 else gap_s))
    if events:
        duration = new[-1] + min(sc.duration_s - events[-1], tail_s)
    else:
        duration = min(sc.duration_s, startup_s)
    remap = {o: round(n, 9) for o, n in zip(old, new)}

    def steps(s: Steps) -> Steps:
        return Steps(tuple(remap[t] for t in s.time_s), s.value)

    return replace(
        sc,
        name=f"{sc.name}@tuning",
        duration_s=round(duration, 9),
        vref_v=steps(sc.vref_v),
        load_ohm=steps(sc.load_ohm),
        vin_v=steps(sc.vin_v),
    )


class _Meter(Controller):
    """Wraps a controller and accumulates the tuning cost's per-segment terms on the fly.

    The simulation then runs with ``record=False`` (memory O(B) instead of O(n B)), so all
    candidates x scenarios fit in one batch. Per column b (scenario ``scenarios[b]``), sample
    k = 0..n_b belongs to the metrics segment j (:func:`boostnet.metrics.segment_bounds`) and adds
    ``(k - start_j) T^2 |e_k|`` to ITAE_j and ``max(0, e_k)`` to the overshoot peak; the error of
    the segment's last sample decides whether it ends inside the 2 % band (the metrics
    definition of "settles": settling_time_s is NaN exactly when it does not).
    """

    def __init__(self, inner: Controller, scenarios: list[Scenario], t_s: float, band: float = 0.02):
        self.inner, self.name, self.pwm = inner, inner.name, inner.pwm
        self.band, self.t_s = band, t_s
        ns = np.array([sc.n_steps(t_s) for sc in scenarios])
        t_grid = np.arange(int(ns.max()) + 1) * t_s
        starts = []
        for sc, n in zip(scenarios, ns):
            starts.append([a for a, _ in segment_bounds(t_grid[: n + 1], sc.event_times())])
        self.n_seg = np.array([len(s) for s in starts])
        width = int(self.n_seg.max())
        big = np.iinfo(np.int64).max
        # starts padded: start of segment j (j < n_seg), then "never"
        self.starts = np.array([s + [big] * (width + 1 - len(s)) for s in starts], dtype=np.int64).T
        self.n_steps = ns
        b = len(scenarios)
        self.itae = np.zeros((width, b))
        self.peak_e = np.zeros((width, b))
        self.last_e = np.zeros((width, b))
        self.last_ref = np.ones((width, b))
        self._cols = np.arange(b)

    def reset(self, ctx: ControlContext) -> None:
        self.inner.reset(ctx)
        self.k = 0
        self.seg = np.zeros(ctx.batch, dtype=np.int64)
        for a in (self.itae, self.peak_e, self.last_e):
            a[:] = 0.0

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        k, cols = self.k, self._cols
        self.seg += self.starts[self.seg + 1, cols] == k
        live = k <= self.n_steps
        e = np.where(live & np.isfinite(vc_v), vc_v - vref_v, 0.0)
        s = self.seg
        age = (k - self.starts[s, cols]) * self.t_s
        self.itae[s, cols] += np.where(live, age * np.abs(e) * self.t_s, 0.0)
        self.peak_e[s, cols] = np.maximum(self.peak_e[s, cols], e)
        self.last_e[s, cols] = np.where(live, e, self.last_e[s, cols])
        self.last_ref[s, cols] = np.where(live, np.abs(vref_v), self.last_ref[s, cols])
        self.k += 1
        return self.inner.decide(vc_v, il_a, vref_v, ctx)


def evaluate_gains(
    gains: dict, scenarios: list[Scenario], model: dict, *, i_max_a: float = 40.0, d_max: float = 0.95
) -> list[dict]:
    """Simulate N gain sets (each gain an array of shape (N,)) on every scenario as ONE batch.

    The batch has B = N x len(scenarios) columns (scenario-major), each with its own gains.
    Returns one dict per scenario with arrays of shape (n_seg, N): ``itae`` (V s^2),
    ``overshoot_pct``, ``settled`` (bool: the segment ends inside the 2 % band), and
    ``diverged`` of shape (N,).
    """
    g = {k: np.atleast_1d(np.asarray(gains[k], dtype=np.float64)) for k in GAINS}
    n, m = g["kp_v"].size, len(scenarios)
    batch = [sc for sc in scenarios for _ in range(n)]
    ctrl = PICascade(**{k: np.tile(v, m) for k, v in g.items()}, i_max_a=i_max_a, d_max=d_max)
    meter = _Meter(ctrl, batch, 1.0 / float(model["fs_hz"]))
    res = simulate(batch, meter, model, on_diverge="record", record=False)
    out = []
    for j in range(m):
        c = slice(j * n, (j + 1) * n)
        ns = int(meter.n_seg[j * n])
        ref = meter.last_ref[:ns, c]
        out.append(
            {
                "itae": meter.itae[:ns, c].copy(),
                "overshoot_pct": 100.0 * meter.peak_e[:ns, c] / ref,
                "settled": np.abs(meter.last_e[:ns, c]) <= meter.band * ref,
                "diverged": res.diverged[c].copy(),
            }
        )
    return out


def verify_gains(
    gains: dict, scenarios: list[Scenario], model: dict, *, i_max_a: float = 40.0, d_max: float = 0.95
) -> dict:
    """Per scenario and segment: boostnet.metrics of one gain set on full scenarios (traces kept)."""
    ctrl = PICascade(**{k: float(gains[k]) for k in GAINS}, i_max_a=i_max_a, d_max=d_max)
    res = simulate(list(scenarios), ctrl, model, on_diverge="record", record=True)
    out = {}
    for b, sc in enumerate(scenarios):
        df = res.metrics(b, pwm=True)
        rows = {
            m: df[df.metric == m].value.tolist()
            for m in (
                "settling_time_s",
                "overshoot_pct",
                "undershoot_pct",
                "steady_state_error_v",
                "peak_il_a",
            )
        }
        rows["diverged"] = bool(res.diverged[b])
        rows["peak_v"] = float(np.nanmax(res.vc_v[: res.samples(b), b]))
        out[sc.name] = rows
    return out


def _cost(
    evals: list[dict],
    ref_itae: list[np.ndarray],
    pm_deg: np.ndarray,
    overshoot_pct: float,
    w_overshoot: float,
    w_unsettled: float,
    w_diverged: float,
    pm_min_deg: float,
    w_margin: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(cost, raw ITAE summed over all segments) per candidate.

    ``ref_itae`` (per scenario, shape (n_seg, 1)) normalises each segment's ITAE; the cost is the
    mean normalised ITAE over all segments of all scenarios plus the penalties.
    """
    terms, itae_sum = [], 0.0
    pen = w_margin * np.maximum(0.0, pm_min_deg - pm_deg)
    for j, ev in enumerate(evals):
        ref = ref_itae[j]
        terms.append(ev["itae"] / np.maximum(ref, 1e-12))
        itae_sum = itae_sum + ev["itae"].sum(axis=0)
        os_ = np.nan_to_num(ev["overshoot_pct"], nan=1e3, posinf=1e3)
        pen = pen + w_overshoot * np.maximum(0.0, os_ - overshoot_pct).sum(axis=0)
        pen = pen + w_unsettled * (~ev["settled"]).sum(axis=0)
        pen = pen + w_diverged * ev["diverged"]
    cost = np.concatenate(terms, axis=0).mean(axis=0) + pen
    return np.where(np.isfinite(cost), cost, np.inf), itae_sum


def kp_i_limit(model: dict, scenarios: list[Scenario]) -> float:
    """Largest inner proportional gain searched: the sampled current loop's pole stays >= 0.5.

    With the feed-forward, one period moves the current by ~ (Vref T / L) kp_i e_i, so the
    sampled error evolves as e(k+1) = (1 - kp_i Vref T / L) e(k): deadbeat at L / (Vref T),
    unstable beyond 2 L / (Vref T). Capping at L / (2 Vref T) (pole 0.5, bandwidth ~fs/9)
    keeps a gain margin of 2 (6 dB) to deadbeat and 4 (12 dB) to instability: with an
    inductance half the model's the loop is deadbeat, still stable.
    """
    vref, _, _ = _operating_point(scenarios)
    return float(model["l_h"]) * float(model["fs_hz"]) / (2.0 * vref)


def outer_phase_margin_deg(gains: dict, model: dict, scenarios: list[Scenario]) -> np.ndarray:
    """Phase margin of the outer (voltage) loop in the averaged small-signal model, per gain set.

    At the worst operating point of the scenarios (highest Vref, lowest Vin, heaviest load R:
    the lowest right-half-plane zero), with I = Vref^2 / (R Vin) and the inner loop closed:

        L_i(s) = (kp_i + ki_i / s) Vref / (L s)                  (current loop, feed-forward on)
        G(s)   = (Vin / Vref) (1 - s L I / Vin) / (C s + 2 / R)  (current -> voltage, from the
                 linearised power balance Vin i = v^2 / R + d/dt (C v^2 / 2 + L i^2 / 2))
        L_o(s) = (kp_v + ki_v / s) L_i / (1 + L_i) G(s) exp(-s T)   (one period of delay)

    Returns 180 deg + the phase of L_o at its gain crossover (the smallest over all crossings
    of |L_o| = 1 on a log grid up to fs / 2); without a crossover 180 if |L_o| < 1 throughout,
    else -180 (not evaluable: counted as no margin).
    """
    vref, vin, r = _operating_point(scenarios)
    g_load = 1.0 / r if math.isfinite(r) else 0.0
    l_h, c_f, fs = float(model["l_h"]), float(model["c_f"]), float(model["fs_hz"])
    kp_v, ki_v, kp_i, ki_i = (np.atleast_1d(np.asarray(gains[k], dtype=np.float64))[None, :] for k in GAINS)
    w = np.logspace(-1.0, math.log10(math.pi * fs), 800)[:, None]
    s = 1j * w
    li = (kp_i + ki_i / s) * vref / (l_h * s)
    i_op = vref * vref * g_load / vin
    plant = (vin / vref) * (1.0 - s * l_h * i_op / vin) / (c_f * s + 2.0 * g_load)
    lo = (kp_v + ki_v / s) * li / (1.0 + li) * plant * np.exp(-s / fs)
    mag = np.log(np.abs(lo))
    ph = np.degrees(np.unwrap(np.angle(lo), axis=0))
    cross = (mag[:-1] >= 0.0) != (mag[1:] >= 0.0)
    frac = mag[:-1] / np.where(cross, mag[:-1] - mag[1:], 1.0)
    ph_c = ph[:-1] + frac * (ph[1:] - ph[:-1])
    pm = np.where(cross, 180.0 + ph_c, np.inf).min(axis=0)
    # No crossover: stable (no margin to lose) if the loop gain stays below 1, else not evaluable.
    none = np.where(mag[0] < 0.0, 180.0, -180.0)
    return np.where(np.isfinite(pm), pm, none)


def tune_cascade(
    model: dict,
    scenarios,
    seed: int = 0,
    *,
    n_candidates=(256, 128, 128),
    spans_dec=(1.0, 0.35, 0.12),
    i_max_a: float = 40.0,
    d_max: float = 0.95,
    startup_s: float = 0.2,
    gap_s: float = 0.1,
    tail_s: float = 0.15,
    overshoot_pct: float = 2.0,
    w_overshoot: float = 1.0,
    w_unsettled: float = 10.0,
    w_diverged: float = 100.0,
    pm_min_deg: float = 45.0,
    w_margin: float = 0.1,
    verify: bool = True,
    scenario_dir: Path | None = None,
) -> dict:
    """Tune PICascade's four gains for ``model`` on ``scenarios`` (module docstring).

    scenarios: Scenario objects or shipped scenario names. Returns the rounded gains
    (``kp_v``, ``ki_v``, ``kp_i``, ``ki_i``), ``itae`` (raw ITAE of those gains summed over the
    segments of the tuning windows, V s^2), ``cost`` and ``cost_start`` (the analytic start's:
    1 + its penalties), ``start`` (the analytic gains), ``history`` (best cost after each round),
    ``n_evaluated``, ``time_s``, and with ``verify`` the metrics of the returned gains on the full
    scenarios (``verified``: per scenario, per segment lists).
    """
    t0 = time.perf_counter()
    if scenario_dir is None and any(isinstance(s, str) for s in scenarios):
        raise ValueError(
            "tune_cascade: scenario names need scenario_dir (the folder of the shipped scenarios)"
        )
    full = [load_scenario(s, Path(scenario_dir)) if isinstance(s, str) else s for s in scenarios]
    if not full:
        raise ValueError("tune_cascade needs at least one scenario")
    if len(n_candidates) != len(spans_dec):
        raise ValueError("n_candidates and spans_dec must have one entry per round")
    windows = [tuning_window(sc, startup_s, gap_s, tail_s) for sc in full]
    start = analytic_design(model, full)
    log_start = np.log10([start[k] for k in GAINS])
    log_hi = np.full(len(GAINS), np.inf)
    log_hi[GAINS.index("kp_i")] = math.log10(kp_i_limit(model, full))
    log_start = np.minimum(log_start, log_hi)
    rng = np.random.default_rng(seed)
    penalties = {
        "overshoot_pct": overshoot_pct,
        "w_overshoot": w_overshoot,
        "w_unsettled": w_unsettled,
        "w_diverged": w_diverged,
        "pm_min_deg": pm_min_deg,
        "w_margin": w_margin,
    }
    kw = {"i_max_a": i_max_a, "d_max": d_max}

    ref_itae = None
    best_log, best_cost = log_start, math.inf
    history, cost_start, n_eval = [], math.nan, 0
    for r, (n, span) in enumerate(zip(n_candidates, spans_dec)):
        logs = best_log[None, :] + rng.uniform(-span, span, size=(int(n), len(GAINS)))
        logs = np.minimum(logs, log_hi)
        if r == 0:
            logs[0] = log_start
        cand = {k: 10.0 ** logs[:, j] for j, k in enumerate(GAINS)}
        evals = evaluate_gains(cand, windows, model, **kw)
        if ref_itae is None:  # the analytic start (candidate 0 of round 0) sets the scale
            ref_itae = [ev["itae"][:, :1].copy() for ev in evals]
        cost, _ = _cost(evals, ref_itae, outer_phase_margin_deg(cand, model, full), **penalties)
        if r == 0:
            cost_start = float(cost[0])
        n_eval += int(n)
        j = int(np.argmin(cost))  # first minimum: deterministic on ties
        if cost[j] < best_cost:
            best_cost, best_log = float(cost[j]), logs[j].copy()
        history.append(best_cost)

    gains = {k: _round_sig(10.0 ** best_log[j]) for j, k in enumerate(GAINS)}
    # The returned (rounded, shipped) gains are what cost and ITAE are reported for.
    pm = outer_phase_margin_deg(gains, model, full)
    cost, itae = _cost(evaluate_gains(gains, windows, model, **kw), ref_itae, pm, **penalties)
    result = {
        **gains,
        "itae": float(itae[0]),
        "cost": float(cost[0]),
        "cost_start": cost_start,
        "phase_margin_deg": float(pm[0]),
        "start": start,
        "history": history,
        "n_evaluated": n_eval,
        "seed": seed,
        **kw,
    }
    if verify:
        result["verified"] = verify_gains(gains, full, model, **kw)
    result["time_s"] = time.perf_counter() - t0
    return result
