"""The DC-microgrid plant (ZIP loads, undervoltage cut-out, source resistance, PV curve, vin ramps)
against an independent oracle: scipy's solve_ivp of the true nonlinear switched ODE.

The simulator (:func:`boostnet.simulation.simulate`) linearises the load's P/v at each period's
starting voltage, replaces a PV curve by the Thevenin line of the segment the current is on at the
period start, and holds a ramped input at its midpoint value; each period it then integrates that
affine system exactly. The oracle integrates the physics itself, one PWM sub-interval at a time,
with DOP853 (rtol 1e-12, atol 1e-12), the diode's turn-off (and turn-on) and the PV breakpoints as
terminal events, load current ``g v + I + P/v`` and source voltage ``E - R_src i`` (or the curve
V(i), or the ramp Vin(t)) as written in boostnet/plant.py's docstring.

How the tolerances are derived (``W(e) = sqrt(L e_i^2 + C e_v^2)``, the energy norm):

* Local error of one period, from the simulator's own state ``x_k``. The true state obeys the
  simulator's affine system plus a forcing ``f = ((V_true(i, t) - V_model(i)) / L, -eps / C)``
  with ``eps = P (v - v0)^2 / (v0^2 v)`` (the tangent's neglected current, >= 0). That affine system
  is dissipative in W (conductance ``g - P/v0^2 >= 0``, resistances >= 0; the ideal diode is a
  monotone relation), so ``W(delta_k) <= int W(f) dt <= sqrt(C) qP + sqrt(L) qS`` with
  ``qP = int eps / C dt`` (V) and ``qS = int |V_true - V_model| / L dt`` (A), integrated by the
  oracle along the true trajectory as extra states. To first order the error *is*
  ``delta_pred = (-y1, qP - y2)``, ``y1 = int (V_true - V_model) / L dt``, ``y2 = int (1-u) y1 / C dt``
  (y2: the capacitor integrating the current error while the diode conducts; a ramp's midpoint
  error only shows there, its first order cancels over the period); the next order is smaller by
  about ``eta = T * rate`` (rate: the plant's fastest rate, 1/sqrt(LC) + R/L + (g + P/v^2)/C).
  Checked: ``W(delta_k - delta_pred_k) <= eta W(delta_pred_k) + nu_k`` and so
  ``W(delta_k) <= b_k = min(sqrt(C) qP + sqrt(L) qS, (1 + eta) W(delta_pred_k)) + nu_k``. The first
  check says the bound is met with near equality (the measured local error is the predicted term),
  so the tolerances are not loose.
* Global error at the samples k T. Two trajectories of the true plant under the same PWM do not
  separate in W (incremental passivity: load current increasing in v, i.e. ``g > P/v^2``, checked
  along both runs; source voltage non-increasing in i; monotone diode), so
  ``W(e_k) <= B_k = sum_{m<k} b_m``; checked at every k. The ratio max W(e_k)/B_k is reported:
  near 1 where the local errors add up coherently (a CPL's tangent always under-draws current).
  Late in a run B_k is looser (W(e) up to 0.08-0.5 of the final B_n, 1.0 with a single error
  period): W does not credit the load's damping, which makes old errors decay.
* ``nu_k = 10 rtol W(x_k)``: the oracle's own error per period (DOP853 holds each step's local error
  near rtol |y|; a period takes a handful of steps). In the cases where the simulator is exact
  (source resistance, PV on one segment) the measured error is at rounding level, far below nu.

The cut-out test (duty 1) has a conductance ``g - P/v^2 < 0`` (the open-loop decay speeds up), so
there the closed form ``v(t)^2 = (v0^2 + P R) exp(-2 t / (R C)) - P R`` replaces the oracle's
passivity argument; the oracle is checked against that closed form too.

Mutants show the comparisons can fail: the tangent without its factor 2, with the wrong sign, or
replaced by a zero-order hold of P/v0 (first order instead of second); a ramp held at the period
start; inputs perturbed by a few per cent (source resistance, breakpoint, irradiance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from boostnet import simulation
from boostnet.controllers import FixedDuty
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate

FS = 20_000.0
T = 1.0 / FS
RTOL, ATOL = 1e-12, 1e-12
NU = 10 * RTOL  # the oracle's error per period, relative to W(x)
PAPER = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=FS, vin_v=70.0)  # conf/plant/paper.yaml
P100U = dict(PAPER, c_f=100e-6)  # conf/plant/paper_100uF.yaml
DCM_PLANT = dict(PAPER, c_f=2.2e-6)  # 1/sqrt(LC) = 6.7 krad/s: w0 T = 0.34 < pi/4 (resolvable)
CURVE = [[0.0, 90.0], [8.0, 80.0], [10.0, 0.0]]  # PV I-V: 1.25 ohm, then 40 ohm past the 8 A knee


# --------------------------------------------------------------------------------------- oracle
def _interp(t, xs, ys):
    if t <= xs[0]:
        return ys[0]
    for j in range(len(xs) - 1):
        if t <= xs[j + 1]:
            return ys[j] + (ys[j + 1] - ys[j]) * (t - xs[j]) / (xs[j + 1] - xs[j])
    return ys[-1]


def _segment(curve, x):
    """The curve's segment index at normalised current x (the last one extends beyond its end)."""
    j = 0
    while j < len(curve) - 2 and x >= curve[j + 1][0]:
        j += 1
    return j


def _pv_v(curve, irr, i):
    """Terminal voltage of the PV curve at current i, the curve's currents scaled by irr."""
    x = i / irr
    (c0, v0), (c1, v1) = curve[_segment(curve, x)], curve[_segment(curve, x) + 1]
    return v0 + (v1 - v0) * (x - c0) / (c1 - c0)


class Oracle:
    """The true switched ODE of a parsed scenario, integrated by solve_ivp per sub-interval.

    State [i, v, qP, y1, y2, qS] (see the module docstring); qP, y1, y2 and qS start at 0 each
    period and measure the neglected terms relative to the simulator's model of that period."""

    def __init__(self, sc, model, duty):
        self.sc = sc
        self.l, self.c, self.rl = model["l_h"], model["c_f"], model["rl_ohm"]
        self.duty = duty
        src = sc.source
        self.rs = src.r_ohm if src is not None else 0.0
        self.ramp = src is not None and src.vin_ramp
        self.curve = tuple(src.pv_iv) if src is not None and src.pv_iv else None

    def value(self, steps, k, default=0.0):
        """A step signal in period k (events act at the nearest period boundary)."""
        out = default
        if steps is not None:
            for t, v in zip(steps.time_s, steps.value):
                if round(t / T) <= k:
                    out = v
        return out

    def drawn(self, k):
        return self.value(self.sc.load_a, k) > 0 or self.value(self.sc.load_w, k) > 0

    def period(self, k, i0, v0, cut):  # noqa: C901 (tools/complexity.txt)
        """One PWM period from (i0, v0) at t = k T: (i, v, qP, y1, y2, qS, diode turn-offs, knees)."""
        sc, l, c, rl, rs = self.sc, self.l, self.c, self.rl, self.rs
        t0 = k * T
        r = self.value(sc.load_ohm, k)
        g = 0.0 if math.isinf(r) else 1.0 / r
        ia = 0.0 if cut else self.value(sc.load_a, k)
        pw = 0.0 if cut else self.value(sc.load_w, k)
        knees = []
        if self.curve is not None:
            curve = self.curve
            irr = self.value(sc.source.irradiance, k, 1.0)
            (ca, va), (cb, vb) = curve[_segment(curve, i0 / irr)], curve[_segment(curve, i0 / irr) + 1]
            slope = (va - vb) / (cb - ca)
            em, rm = va + slope * ca, slope / irr + rs  # the simulator's Thevenin line of this period
            knees = [irr * cc for cc, _ in curve[1:-1]]

            def vs(i, t):
                return _pv_v(curve, irr, i) - rs * i

        elif self.ramp:
            xs, ys = sc.vin_v.time_s, sc.vin_v.value
            em, rm = _interp(t0 + T / 2, xs, ys), rs

            def vs(i, t):
                return _interp(t, xs, ys) - rs * i

        else:
            e = self.value(sc.vin_v, k)
            em, rm = e, rs

            def vs(i, t):
                return e - rs * i

        def rhs(sub):
            def f(t, y):
                i, v, y1 = y[0], y[1], y[3]
                iload = g * v + ia + pw / v
                ep = pw * (v - v0) ** 2 / (v0 * v0 * v) / c
                if sub == "dcm":
                    return [0.0, -iload / c, ep, 0.0, 0.0, 0.0]
                vsrc = vs(i, t)
                dvm = (vsrc - (em - rm * i)) / l
                if sub == "on":
                    return [(vsrc - rl * i) / l, -iload / c, ep, dvm, 0.0, abs(dvm)]
                return [(vsrc - rl * i - v) / l, (i - iload) / c, ep, dvm, y1 / c, abs(dvm)]

            return f

        t_on, t_end = t0 + self.duty * T, t0 + T
        marks = {t0, t_on, t_end}
        if self.ramp:  # the ramp's corners, and its midpoint (where |Vin(t) - Vin_mid| has a kink)
            marks |= {t for t in sc.vin_v.time_s if t0 < t < t_end} | {t0 + T / 2}
        marks = sorted(marks)
        y = [i0, v0, 0.0, 0.0, 0.0, 0.0]
        n_off = n_knee = 0
        sub = None
        for a, b in zip(marks, marks[1:]):
            if b <= a:
                continue
            if a < t_on:
                sub = "on"
            elif sub in (None, "on"):  # the OFF part starts: the diode conducts unless blocked
                sub = "dcm" if (y[0] <= 0.0 and y[1] >= vs(0.0, a)) else "cond"
            pending = list(knees)  # i is monotone inside a sub-interval: each knee once at most
            while a < b:
                events, kinds = [], []
                for knee in pending:

                    def at_knee(t, yy, knee=knee):
                        return yy[0] - knee

                    at_knee.terminal = True
                    events.append(at_knee)
                    kinds.append(knee)
                if sub == "cond":

                    def diode_off(t, yy):
                        return yy[0]

                    diode_off.terminal, diode_off.direction = True, -1
                    events.append(diode_off)
                    kinds.append("off")
                elif sub == "dcm":

                    def diode_on(t, yy):
                        return yy[1] - vs(0.0, t)

                    diode_on.terminal, diode_on.direction = True, -1
                    events.append(diode_on)
                    kinds.append("on")
                sol = solve_ivp(
                    rhs(sub), (a, b), y, method="DOP853", rtol=RTOL, atol=ATOL, events=events or None
                )
                assert sol.success, sol.message
                y, a = list(sol.y[:, -1]), sol.t[-1]
                if sol.status == 1:
                    hit = next(q for q, te in enumerate(sol.t_events) if len(te))
                    y = list(sol.y_events[hit][0])
                    if kinds[hit] == "off":
                        sub, y[0] = "dcm", 0.0
                        n_off += 1
                    elif kinds[hit] == "on":
                        sub = "cond"
                    else:
                        pending.remove(kinds[hit])
                        n_knee += 1
        return (*y, n_off, n_knee)

    def run(self, n, i0, v0):
        """The true trajectory at k T; the cut-out checked at each period start as the simulator
        does. Returns (x (n+1, 2), cut period or None, periods with a diode turn-off, with a knee)."""
        x = np.zeros((n + 1, 2))
        x[0] = i0, v0
        cut, cut_k, n_off, n_knee = False, None, 0, 0
        for k in range(n):
            if not cut and self.drawn(k) and x[k, 1] < self.sc.load_cutout_v:
                cut, cut_k = True, k
            out = self.period(k, x[k, 0], x[k, 1], cut)
            x[k + 1] = out[:2]
            n_off += out[6] > 0
            n_knee += out[7] > 0
        return x, cut_k, n_off, n_knee

    def local(self, il, vc, cut_k):
        """One true period from each simulated state: (n, 8) as :meth:`period`."""
        return np.array(
            [self.period(k, il[k], vc[k], cut_k is not None and k >= cut_k) for k in range(len(il) - 1)]
        )


# ----------------------------------------------------------------------------------- comparison
def _scenario(name, n, **raw):
    return parse_scenario(dict(name=name, duration_s=n * T, **raw))


# name: (scenario keys, model, duty, periods)
CASES = {
    # 1. CPL beside a resistor, CCM: 1/R = 0.1 S > P/v^2 = 0.04..0.045 S (open loop stable).
    "cpl_ccm": (
        dict(vref_v=[[0, 120]], load_ohm=[[0, 10.0]], load_w=[[0, 400.0]], load_cutout_v=40.0),
        P100U,
        0.3,
        400,
    ),
    "cpl_ccm_paper": (
        dict(vref_v=[[0, 120]], load_ohm=[[0, 10.0]], load_w=[[0, 400.0]], load_cutout_v=40.0),
        PAPER,
        0.3,
        400,
    ),
    # 2. ZIP: resistor + constant current + constant power, with a step of each of I and P.
    "zip_ccm": (
        dict(
            vref_v=[[0, 120]],
            load_ohm=[[0, 10.0]],
            load_a=[[0, 2.0], [300 * T, 4.0]],
            load_w=[[0, 300.0], [200 * T, 500.0]],
            load_cutout_v=40.0,
        ),
        P100U,
        0.3,
        400,
    ),
    # 3. CPL in DCM: 16 mA of load, 2.2 uF; 0.6 W CPL beside 1.7 W in 10 kOhm.
    "cpl_dcm": (
        dict(vref_v=[[0, 150]], load_ohm=[[0, 1e4]], load_w=[[0, 0.6]], load_cutout_v=40.0),
        DCM_PLANT,
        0.3,
        400,
    ),
    # 3b. a whole ZIP load in DCM: 10 kOhm + 4 mA + 0.3 W on 2.2 uF.
    "zip_dcm": (
        dict(
            vref_v=[[0, 150]], load_ohm=[[0, 1e4]], load_a=[[0, 0.004]], load_w=[[0, 0.3]], load_cutout_v=40.0
        ),
        DCM_PLANT,
        0.3,
        400,
    ),
    # 4. source resistance, CCM (resistor load) and DCM (with the CPL).
    "src_ccm": (dict(vref_v=[[0, 150]], load_ohm=[[0, 20.0]], source=dict(r_ohm=0.5)), P100U, 0.4, 400),
    "src_dcm": (
        dict(
            vref_v=[[0, 150]],
            load_ohm=[[0, 1e4]],
            load_w=[[0, 0.6]],
            load_cutout_v=40.0,
            source=dict(r_ohm=2.0),
        ),
        DCM_PLANT,
        0.3,
        400,
    ),
    # 5. PV: on the first segment throughout (irradiance step 1 -> 0.7: the knee moves to 5.6 A);
    # from start-up through the knee once; at the knee (each period's ripple straddles it).
    "pv_one": (
        dict(
            vref_v=[[0, 200]],
            load_ohm=[[0, 80.0]],
            source=dict(pv_iv=CURVE, irradiance=[[0, 1.0], [200 * T, 0.7]]),
        ),
        P100U,
        0.5,
        400,
    ),
    "pv_cross": (dict(vref_v=[[0, 150]], load_ohm=[[0, 36.0]], source=dict(pv_iv=CURVE)), P100U, 0.5, 400),
    "pv_knee": (dict(vref_v=[[0, 150]], load_ohm=[[0, 40.0]], source=dict(pv_iv=CURVE)), P100U, 0.5, 300),
    # PV in DCM (segment 0 at i = 0: the open-circuit voltage), irradiance halved at period 100.
    "pv_dcm": (
        dict(
            vref_v=[[0, 150]],
            load_ohm=[[0, 1e4]],
            load_w=[[0, 0.6]],
            load_cutout_v=40.0,
            source=dict(pv_iv=CURVE, irradiance=[[0, 1.0], [100 * T, 0.5]]),
        ),
        DCM_PLANT,
        0.3,
        300,
    ),
    # 6. vin ramps: up 20 V in 2 ms (1e4 V/s), down 15 V in 2 ms.
    "ramp": (
        dict(
            vref_v=[[0, 150]],
            load_ohm=[[0, 20.0]],
            source=dict(vin_ramp=True),
            vin_v=[[0, 60.0], [0.004, 60.0], [0.006, 80.0], [0.012, 80.0], [0.014, 65.0]],
        ),
        P100U,
        0.4,
        400,
    ),
    # all at once: ZIP load, source resistance, ramped EMF
    "mixed": (
        dict(
            vref_v=[[0, 150]],
            load_ohm=[[0, 10.0]],
            load_a=[[0, 1.0]],
            load_w=[[0, 300.0]],
            load_cutout_v=40.0,
            source=dict(r_ohm=0.3, vin_ramp=True),
            vin_v=[[0, 70.0], [0.005, 80.0]],
        ),
        P100U,
        0.3,
        300,
    ),
}
INITIAL = {  # near each operating point, with a transient left to settle
    "cpl_ccm": dict(vc_v=95.0, il_a=20.0),
    "cpl_ccm_paper": dict(vc_v=95.0, il_a=20.0),
    "zip_ccm": dict(vc_v=95.0, il_a=20.0),
    "cpl_dcm": dict(vc_v=110.0, il_a=0.0),
    "zip_dcm": dict(vc_v=110.0, il_a=0.0),
    "src_ccm": dict(vc_v=100.0, il_a=8.0),
    "src_dcm": dict(vc_v=110.0, il_a=0.0),
    "pv_one": dict(vc_v=169.4, il_a=4.235),
    "pv_cross": dict(vc_v=90.0, il_a=0.0),
    "pv_knee": dict(vc_v=160.0, il_a=8.0),
    "ramp": dict(vc_v=100.0, il_a=8.0),
    "pv_dcm": dict(vc_v=120.0, il_a=0.0),
    "mixed": dict(vc_v=95.0, il_a=20.0),
}


@dataclass
class Comparison:
    name: str
    sc: object
    model: dict
    il: np.ndarray  # simulated, at k T
    vc: np.ndarray
    x: np.ndarray  # the oracle's true trajectory (n+1, 2)
    loc: np.ndarray  # the oracle's one period from each simulated state (n, 8)
    cut_sim: int | None
    cut_true: int | None
    n_off: int
    n_knee: int
    eta: float

    def w(self, ei, ev):
        return np.sqrt(self.model["l_h"] * ei**2 + self.model["c_f"] * ev**2)

    @property
    def nu(self):
        return NU * self.w(self.il[:-1], self.vc[:-1])

    @property
    def local_bound(self):
        """b_k of the module docstring (W units)."""
        qp, y1, y2, qs = self.loc[:, 2], self.loc[:, 3], self.loc[:, 4], self.loc[:, 5]
        rigorous = np.sqrt(self.model["c_f"]) * qp + np.sqrt(self.model["l_h"]) * qs
        predicted = (1 + self.eta) * self.w(-y1, qp - y2)
        return np.minimum(rigorous, predicted) + self.nu

    @property
    def bound(self):
        """B_k: the global tolerance at each sample, W units."""
        return np.r_[0.0, np.cumsum(self.local_bound)]

    def global_error(self, il=None, vc=None):
        il = self.il if il is None else il
        vc = self.vc if vc is None else vc
        return il - self.x[:, 0], vc - self.x[:, 1]


def _simulate(sc, model, duty):
    res = simulate([sc], FixedDuty(duty), model)
    cut = res.load_cut_at_s[0] if res.load_cut_at_s is not None else math.nan
    return res, res.il_a[:, 0].copy(), res.vc_v[:, 0].copy(), None if math.isnan(cut) else int(round(cut / T))


def _rate(sc, model, curve_r=0.0):
    """The plant's fastest rate (1/s) for eta = T * rate."""
    l, c = model["l_h"], model["c_f"]
    g = 1.0 / min(sc.load_ohm.value)
    p = max(sc.load_w.value) / sc.load_cutout_v**2 if sc.load_w is not None else 0.0
    rs = sc.source.r_ohm if sc.source is not None else 0.0
    return 1.0 / math.sqrt(l * c) + (model["rl_ohm"] + rs + curve_r) / l + (g + p) / c


@cache
def compare(name) -> Comparison:
    raw, model, duty, n = CASES[name]
    sc = _scenario(name, n, initial=INITIAL[name], **raw)
    _, il, vc, cut_sim = _simulate(sc, model, duty)
    oracle = Oracle(sc, model, duty)
    x, cut_true, n_off, n_knee = oracle.run(n, il[0], vc[0])
    loc = oracle.local(il, vc, cut_sim)
    curve_r = 0.0
    if sc.pv:
        pts = np.array(sc.source.pv_iv)
        irr = min(sc.source.irradiance.value) if sc.source.irradiance is not None else 1.0
        curve_r = float(np.max(-np.diff(pts[:, 1]) / np.diff(pts[:, 0]))) / irr
    eta = T * _rate(sc, model, curve_r)
    return Comparison(name, sc, model, il, vc, x, loc, cut_sim, cut_true, n_off, n_knee, eta)


def check(name, **expect) -> str:
    """The local and global checks of the module docstring; returns the measured numbers."""
    cmp = compare(name)
    sc, l, c = cmp.sc, cmp.model["l_h"], cmp.model["c_f"]
    # Incremental passivity needs the load current increasing in v along both runs.
    if sc.load_w is not None:
        g = 1.0 / min(sc.load_ohm.value)
        v_lo = min(cmp.vc.min(), cmp.x[:, 1].min())
        assert g > max(sc.load_w.value) / v_lo**2, f"{name}: open loop not passive at {v_lo} V"
    assert cmp.cut_sim is None and cmp.cut_true is None
    d_i, d_v = cmp.il[1:] - cmp.loc[:, 0], cmp.vc[1:] - cmp.loc[:, 1]
    qp, y1, y2 = cmp.loc[:, 2], cmp.loc[:, 3], cmp.loc[:, 4]
    w_local = cmp.w(d_i, d_v)
    w_pred = cmp.w(-y1, qp - y2)
    dev = cmp.w(d_i + y1, d_v - (qp - y2))
    e_i, e_v = cmp.global_error()
    w_err, bound = cmp.w(e_i, e_v), cmp.bound
    big = w_pred > 10 * cmp.nu  # periods where the neglected term stands out of the oracle's noise
    msg = (
        f"{name}: global max|e_v| = {np.abs(e_v).max():.3e} V, max|e_i| = {np.abs(e_i).max():.3e} A; "
        f"tolerance at the end {bound[-1] / math.sqrt(c):.3e} V / {bound[-1] / math.sqrt(l):.3e} A "
        f"(W {bound[-1]:.3e}); max_k W(e_k)/B_k = {np.max(w_err[1:] / bound[1:]):.3f}, "
        f"max_k W(e_k)/B_n = {w_err.max() / bound[-1]:.3f}; local: "
        f"max W(delta) = {w_local.max():.3e}, max W(delta)/b = {np.max(w_local / cmp.local_bound):.3f}, "
        f"max deviation from the predicted term / W(pred) = "
        f"{(np.max(dev[big] / w_pred[big]) if big.any() else 0.0):.4f} (eta {cmp.eta:.3f}, "
        f"{int(big.sum())} periods above noise); oracle noise allowance nu <= {cmp.nu.max():.1e}; "
        f"diode turn-offs in {cmp.n_off} periods, knees crossed in {cmp.n_knee}"
    )
    print(msg)
    assert np.all(dev <= cmp.eta * w_pred + cmp.nu), msg
    assert np.all(w_local <= cmp.local_bound), msg
    assert np.all(w_err <= bound), msg
    for key, want in expect.items():
        got = {"n_off": cmp.n_off, "n_knee": cmp.n_knee, "big": int(big.sum())}[key]
        assert want(got), f"{msg}; {key} = {got}"
    return msg


# ------------------------------------------------------------------------------------ the tests
@pytest.mark.parametrize("name", ["cpl_ccm", "cpl_ccm_paper"])
def test_cpl_with_resistor_ccm(name):
    """CPL + resistor, CCM, fixed duty. 100 uF: ripple ~2 V at 100 V; the tangent's local error (up
    to 3.0e-4 V per period) is the predicted qP within 3.5 % (eta 0.23) and meets its bound b_k at
    0.98; globally max|e_v| = 4.9e-3 V, max|e_i| = 1.0e-3 A, W(e_k) <= B_k at every k (ratio up to
    0.98 early; B at the end 0.12 V: the bound does not credit the load's damping). 0.1 F: ripple
    mV, the tangent's error (1e-13 V per period) is below the oracle's noise; measured 1.1e-10 V
    against the noise allowance (3.8e-7 V at the end)."""
    check(name, n_off=lambda n: n == 0, big=lambda n: n == 400 if name == "cpl_ccm" else True)


def test_zip_load_ccm():
    """Z + I + P with steps of P (300 -> 500 W at period 200) and I (2 -> 4 A at 300): the I part is
    exact (affine), the P part's tangent error as for the CPL: up to 1.1e-3 V per period, measured
    globally max|e_v| = 1.9e-2 V, max|e_i| = 4.0e-3 A, W(e_k)/B_k up to 0.98."""
    check("zip_ccm", n_off=lambda n: n == 0, big=lambda n: n == 400)


def test_cpl_dcm():
    """CPL + resistor in DCM: the diode turns off inside every period (oracle event) and the
    simulated current is 0 at every sample. Tangent error up to 4.8e-7 V per period (ripple ~0.4 V,
    2.2 uF), 40-400 x the oracle's noise allowance; globally max|e_v| = 1.2e-5 V, W(e_k)/B_k up to
    0.996 (B at the end 4.4e-5 V)."""
    check("cpl_dcm", n_off=lambda n: n == 400, big=lambda n: n == 400)
    assert np.all(compare("cpl_dcm").il == 0.0)


def test_zip_load_dcm():
    """The whole ZIP load (R, I and P) in DCM: the diode turns off inside every period and the
    simulated current is 0 at every sample; the tangent's error within its bound, as for the CPL
    (measured max|e_v| = 5.2e-6 V over 400 periods)."""
    check("zip_dcm", n_off=lambda n: n == 400, big=lambda n: n == 400)
    assert np.all(compare("zip_dcm").il == 0.0)


@pytest.mark.parametrize("name", ["src_ccm", "src_dcm"])
def test_source_resistance(name):
    """A series source resistance adds to rL and keeps the affine model exact: the resistor-only
    CCM case agrees to rounding (4.5e-12 V, 9.3e-13 A; tolerance: the oracle's noise allowance,
    5.6e-7 V at the end); the DCM case (with a CPL) carries only the tangent's error (1.2e-5 V,
    W(e_k)/B_k up to 0.996)."""
    dcm = name == "src_dcm"
    check(name, n_off=lambda n: n == (400 if dcm else 0))
    if dcm:
        assert np.all(compare(name).il == 0.0)


@pytest.mark.parametrize("name", ["pv_one", "pv_cross", "pv_knee", "pv_dcm"])
def test_pv_curve(name):
    """PV I-V curve. On one segment (with an irradiance step scaling its currents) the Thevenin line
    is exact: agreement to rounding. Crossing the 8 A knee, the periods that straddle it carry a
    local error ~ (R2 - R1) int (i - 8 A)^+ dt / L, first order in the ripple beyond the knee (up to
    1.4e-2 A per period here); the bound is this term, met with near equality (0.997). Measured:
    one segment 7.2e-12 V / 5.9e-13 A; start-up through the knee (one period straddles it)
    3.7e-3 V / 3.5e-3 A; at the knee (279 of 300 periods straddle it) 0.58 V / 7.9e-2 A, the
    simulator's documented first-order limit there. In DCM (with a CPL) the curve's first segment is
    exact and the tangent's error is what is left (3.0e-5 V)."""
    want = {"pv_one": 0, "pv_cross": 1, "pv_knee": 250, "pv_dcm": 0}
    dcm = name == "pv_dcm"
    check(
        name,
        n_off=lambda n: n >= 250 if dcm else n == 0,
        n_knee=lambda n: n >= want[name] if want[name] else n == 0,
        big=lambda n: n >= 250 if dcm else True,
    )


def test_mixed_zip_source_resistance_and_ramp():
    """ZIP load, source resistance and a ramped EMF together: the tangent's error dominates, the
    ramp's midpoint error adds its (smaller) predicted term."""
    check("mixed", n_off=lambda n: n == 0, big=lambda n: n == 300)


def test_vin_ramp():
    """vin ramped (1e4 V/s up, 7.5e3 V/s down), held at each period's midpoint value: the first
    order of its error cancels over the period and what is left (the capacitor integrating the
    current's error while the diode conducts, up to 6.7e-5 V per period) is the predicted term
    (within 3.2 %, eta 0.075); the rigorous bound int |Vin(t) - Vin_mid| dt / L is ~100x looser and
    not the one that binds. Globally max|e_v| = 1.3e-3 V, max|e_i| = 1.5e-4 A, W(e_k)/B_k <= 0.92."""
    check("ramp", n_off=lambda n: n == 0, big=lambda n: n >= 70)


def test_cpl_cutout_closed_form():
    """Duty 1: the switch held ON leaves C dv/dt = -P/v - v/R, whose solution is
    v(t)^2 = (v0^2 + P R) exp(-2 t/(R C)) - P R, below the cut-out v(t) = v_c exp(-(t - t_c)/(R C)).
    The cut-out is checked at period starts: load_cut_at_s is the first k T with v(k T) < 50 V
    (t_c = 1.438 ms: period 29). Tolerance: the tangent's local errors (each 0.8-1.07 x its qP_k)
    propagated by the exact, here expanding, flow; measured max|e_v| = 1.13e-2 V against 1.20e-2 V
    (0.94), 50x below the voltage's distance to the cut-out at the samples around it."""
    l, c, rl, vin = P100U["l_h"], P100U["c_f"], P100U["rl_ohm"], P100U["vin_v"]
    r, p, v0, v_cut, n = 100.0, 200.0, 100.0, 50.0, 100
    sc = _scenario(
        "cpl_cutout",
        n,
        vref_v=[[0, 120]],
        load_ohm=[[0, r]],
        load_w=[[0, p]],
        load_cutout_v=v_cut,
        initial=dict(vc_v=v0, il_a=0.0),
    )
    res, il, vc, cut_sim = _simulate(sc, P100U, 1.0)
    tau = r * c

    def flow(v, t, on=True):  # the closed form over t from v
        return math.sqrt((v * v + p * r) * math.exp(-2 * t / tau) - p * r) if on else v * math.exp(-t / tau)

    t_c = tau / 2 * math.log((v0**2 + p * r) / (v_cut**2 + p * r))  # v(t_c) = 50 V: 1.438 ms
    k_c = math.ceil(t_c / T)  # 29: the first sample below the cut-out
    assert (k_c - 1) * T < t_c <= k_c * T
    # The closed form at k T; i(t) of the ON switch: Vin/rL + (i0 - Vin/rL) exp(-rL t / L).
    v_true = np.array(
        [flow(v0, k * T) if k <= k_c else flow(flow(v0, k_c * T), (k - k_c) * T, False) for k in range(n + 1)]
    )
    i_true = vin / rl * (1 - np.exp(-rl * np.arange(n + 1) * T / l))
    # The oracle agrees with the closed form (so it also checks the oracle), its cut at k_c too.
    x, cut_true, _, _ = Oracle(sc, P100U, 1.0).run(n, 0.0, v0)
    assert cut_true == k_c
    np.testing.assert_allclose(x[:, 1], v_true, rtol=1e-9)
    np.testing.assert_allclose(x[:, 0], i_true, rtol=1e-9, atol=1e-12)
    # Simulated: cut at the same period, once, and the load it shows is then the resistor alone.
    assert cut_sim == k_c and res.load_cut_at_s[0] == pytest.approx(k_c * T, abs=1e-15)
    assert res.load_cuts[0] == 1
    np.testing.assert_allclose(res.load_ohm[k_c:, 0], r, rtol=1e-12)
    np.testing.assert_allclose(il, i_true, rtol=1e-9, atol=1e-12)  # the ON current is exact
    # Tolerance before the cut: the tangent's local error delta_k is >= 0 and at most qP_k (as in
    # the module docstring; int eps dt / C along the closed form, Gauss-Legendre), times
    # (1 + eta) for the growth inside the period; propagated by the (increasing) exact flow:
    # B_{k+1} = F(v_k + B_k) - F(v_k) + (1 + eta) qP_k.
    nodes, weights = np.polynomial.legendre.leggauss(16)
    s = (nodes + 1) * T / 2
    eta = T * (p / v_cut**2 - 1 / r) / c * 2  # the decay's growth rate (P/v^2 - g)/C, twice
    bound = np.zeros(n + 1)
    q = np.zeros(k_c)
    for k in range(k_c):
        vk = vc[k]
        vt = np.sqrt((vk * vk + p * r) * np.exp(-2 * s / tau) - p * r)
        q[k] = np.sum(weights * p * (vt - vk) ** 2 / (vk * vk * vt)) * T / 2 / c
        delta = vc[k + 1] - flow(vk, T)
        assert -1e-12 <= delta <= (1 + eta) * q[k] and delta >= 0.8 * q[k], (k, delta, q[k])
        bound[k + 1] = flow(v_true[k] + bound[k], T) - flow(v_true[k], T) + (1 + eta) * q[k] + 1e-12 * v0
    # After the cut the simulator decays as the resistor alone, exactly, and the error with it.
    np.testing.assert_allclose(vc[k_c:], vc[k_c] * np.exp(-np.arange(n + 1 - k_c) * T / tau), rtol=1e-12)
    bound[k_c + 1 :] = bound[k_c] * np.exp(-np.arange(1, n + 1 - k_c) * T / tau)
    err = vc - v_true
    msg = (
        f"cut-out: t_c = {t_c * 1e3:.4f} ms, cut at period {cut_sim} (expected {k_c}); max|e_v| = "
        f"{np.abs(err).max():.3e} V (at the cut {err[k_c]:.3e} V), tolerance {bound.max():.3e} V, "
        f"max e/B = {np.max(np.abs(err[1:]) / bound[1:]):.3f}; margin of the cut: v(28T) - 50 = "
        f"{v_true[k_c - 1] - v_cut:.3f} V, 50 - v(29T) = {v_cut - v_true[k_c]:.3f} V"
    )
    print(msg)
    assert np.all(np.abs(err) <= bound + 1e-12), msg
    # The cut is robust: the simulator's error is far smaller than the voltage's distance to 50 V.
    assert bound[k_c] < 0.1 * min(v_true[k_c - 1] - v_cut, v_cut - v_true[k_c]), msg


# ------------------------------------------------------------------------------------ can fail
def _mutant_ratio(name, il, vc):
    cmp = compare(name)
    w_err = cmp.w(*cmp.global_error(il, vc))
    return float(np.max(w_err[1:] / cmp.bound[1:]))


MUTANTS = {
    "no_factor_2": lambda v, g, i_a, p_w: (g - p_w / (v * v), i_a + p_w / v),
    "wrong_sign": lambda v, g, i_a, p_w: (g + p_w / (v * v), i_a + 2.0 * p_w / v),
    "zero_order_hold": lambda v, g, i_a, p_w: (g, i_a + p_w / v),  # exact at v0, first order
}


@pytest.mark.parametrize("mutant", sorted(MUTANTS))
@pytest.mark.parametrize("name", ["cpl_ccm", "zip_ccm", "cpl_dcm"])
def test_tangent_mutants_fail_the_comparison(monkeypatch, name, mutant):
    """The same comparison (same oracle trajectory, same tolerance B_k) fails with zip_tangent
    mutated; the zero-order hold P/v0 is exact at the period start and misses only the first order
    of P/v's change inside the period."""
    cmp = compare(name)
    raw, model, duty, n = CASES[name]
    monkeypatch.setattr(simulation, "zip_tangent", MUTANTS[mutant])
    _, il, vc, _ = _simulate(cmp.sc, model, duty)
    ratio = _mutant_ratio(name, il, vc)
    print(f"{name} with {mutant}: max_k W(e_k)/B_k = {ratio:.3g}")
    assert ratio > 1.5, f"{name} with {mutant}: max_k W(e_k)/B_k = {ratio:.3g} (should fail)"


def _perturbed(name, **change):
    raw, model, duty, n = CASES[name]
    raw = {**raw, **change}
    return _simulate(_scenario(name, n, initial=INITIAL[name], **raw), model, duty)


@pytest.mark.parametrize(
    "name, change",
    [
        # the ramp held at the period start instead of the midpoint (its corners T/2 later)
        (
            "ramp",
            dict(
                vin_v=[
                    [0, 60.0],
                    [0.004 + T / 2, 60.0],
                    [0.006 + T / 2, 80.0],
                    [0.012 + T / 2, 80.0],
                    [0.014 + T / 2, 65.0],
                ]
            ),
        ),
        ("src_ccm", dict(source=dict(r_ohm=0.49))),  # 10 mOhm less source resistance
        ("src_dcm", dict(source=dict(r_ohm=1.9))),
        ("pv_one", dict(source=dict(pv_iv=CURVE, irradiance=[[0, 1.0], [200 * T, 0.71]]))),
        ("pv_cross", dict(source=dict(pv_iv=[[0.0, 90.0], [8.05, 79.9375], [10.0, 0.0]]))),  # knee +50 mA
        ("pv_knee", dict(source=dict(pv_iv=[[0.0, 90.0], [8.05, 79.9375], [10.0, 0.0]]))),
    ],
    ids=[
        "ramp_at_start",
        "src_ccm_r-2%",
        "src_dcm_r-5%",
        "pv_irradiance+1%",
        "pv_cross_knee+50mA",
        "pv_knee+50mA",
    ],
)
def test_small_input_changes_fail_the_comparison(name, change):
    """The tolerances resolve the modelled effects: the same comparison fails when the simulator is
    given slightly different inputs (as a simulator that mishandled them would compute)."""
    _, il, vc, _ = _perturbed(name, **change)
    ratio = _mutant_ratio(name, il, vc)
    print(f"{name} perturbed {change}: max_k W(e_k)/B_k = {ratio:.3g}")
    assert ratio > 1.5, f"{name} perturbed: max_k W(e_k)/B_k = {ratio:.3g} (should fail)"
