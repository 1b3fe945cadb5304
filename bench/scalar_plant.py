"""Plain-Python scalar baseline: the same exact per-mode maps as ``boostnet.plant``, one scenario at a time.

Everything here is ``math`` on Python floats: no numpy in the loop. It is the reference the
vectorised simulator's throughput is compared with (bench_sim) and a second, independent
transcription of the plant (``tests/test_bench_smoke.py`` checks both agree to rounding).

Model (docs/paper-notes.md section 2, see boostnet/plant.py): state (i_L, v_C), load conductance g,
* ON:  L di/dt = Vin - rL i,      C dv/dt = -g v
* OFF: L di/dt = Vin - rL i - v,  C dv/dt = i - g v   while the diode conducts (i > 0)
* DCM: i = 0,                     C dv/dt = -g v      once the current reached zero.
Each mode's flow over an interval tau is the closed-form matrix exponential; the diode
turn-off instant inside an OFF interval is found by bracketed Newton on the closed-form current,
as in the vectorised plant. The expert is the N = 1 current-reference MPC of
``boostnet.controllers.mpc`` (constant bias, no load feed-forward), ties to OFF.
"""

from __future__ import annotations

import math


def on_coeffs(tau: float, l_h: float, c_f: float, rl: float, g: float):
    """Switch ON over tau: i' = a_i i + vin b_i ; v' = a_v v."""
    a = rl / l_h
    at = a * tau
    a_i = math.exp(-at)
    phi = -math.expm1(-at) / (a if a > 0 else 1.0) if at > 1e-12 else tau * (1.0 - at / 2.0)
    return a_i, phi / l_h, math.exp(-g * tau / c_f)


def _cosh_sinhc(q2: float, t: float):
    r = math.sqrt(abs(q2))
    rt = r * t
    if q2 > 0:
        ch, sh = math.cosh(rt), math.sinh(rt)
    else:
        ch, sh = math.cos(rt), math.sin(rt)
    sh = sh / (r if r > 0 else 1.0)
    if rt < 1e-4:
        q2t2 = q2 * t * t
        ch = 1.0 + q2t2 / 2.0 + q2t2 * q2t2 / 24.0
        sh = t * (1.0 + q2t2 / 6.0 + q2t2 * q2t2 / 120.0)
    return ch, sh


def off_coeffs(tau: float, l_h: float, c_f: float, rl: float, g: float):
    """Switch OFF, diode conducting, over tau: (p11, p12, p21, p22, e1, e2), x' = P x + vin e."""
    a = rl / l_h
    gc = g / c_f
    s = -(a + gc) / 2.0
    h = (a - gc) / 2.0
    q2 = h * h - 1.0 / (l_h * c_f)
    ch, sh = _cosh_sinhc(q2, tau)
    es = math.exp(s * tau)
    p11 = es * (ch - h * sh)
    p12 = es * (-sh / l_h)
    p21 = es * (sh / c_f)
    p22 = es * (ch + h * sh)
    ve = 1.0 / (1.0 + rl * g)
    ie = g * ve
    return p11, p12, p21, p22, ie - (p11 * ie + p12 * ve), ve - (p21 * ie + p22 * ve)


def dcm_finish(i0: float, v0: float, tau: float, vin: float, l_h: float, c_f: float, rl: float, g: float):
    """OFF interval in which the diode turns off: zero of i(t) by bracketed Newton, then DCM decay."""
    blocked = i0 <= 0.0 and v0 >= vin
    if blocked:
        t = 0.0
    else:
        p11, p12, _, _, e1, _ = off_coeffs(tau, l_h, c_f, rl, g)
        i_hi = p11 * i0 + p12 * v0 + vin * e1
        denom = i0 - i_hi
        t = min(max(tau * i0 / (denom if denom > 0 else 1.0), 0.0), tau)
        t_lo, t_hi = 0.0, tau
        for _ in range(8):
            p11, p12, p21, p22, e1, e2 = off_coeffs(t, l_h, c_f, rl, g)
            it = p11 * i0 + p12 * v0 + vin * e1
            vt = p21 * i0 + p22 * v0 + vin * e2
            if it > 0:
                t_lo = t
            else:
                t_hi = t
            didt = (vin - rl * it - vt) / l_h
            step = it / didt if didt < 0 else 0.0
            t_new = t - step
            bad = t_new < t_lo or t_new > t_hi or didt >= 0
            t = 0.5 * (t_lo + t_hi) if bad else t_new
            if not bad and abs(step) <= 1e-13 * tau:
                break
    if blocked:
        v_star = v0
    else:
        _, _, p21, p22, _, e2 = off_coeffs(t, l_h, c_f, rl, g)
        v_star = p21 * i0 + p22 * v0 + vin * e2
    return 0.0, v_star * math.exp(-g * (tau - t) / c_f)


def maps(l_h: float, c_f: float, rl: float, g: float, t_s: float) -> tuple:
    """One-period maps of both switch states: (a_i, b_i, a_v, p11, p12, p21, p22, e1, e2)."""
    return on_coeffs(t_s, l_h, c_f, rl, g) + off_coeffs(t_s, l_h, c_f, rl, g)


def step_switch(i: float, v: float, u: int, vin: float, m: tuple, l_h, c_f, rl, g, t_s):
    """One period with the switch held at u (exact, DCM included)."""
    a_i, b_i, a_v, p11, p12, p21, p22, e1, e2 = m
    if u:
        return a_i * i + vin * b_i, a_v * v
    if i <= 0.0 and v >= vin:
        return 0.0, a_v * v  # diode blocked all period: the capacitor discharges into the load
    i_new = p11 * i + p12 * v + vin * e1
    if i_new < 0.0:
        return dcm_finish(i, v, t_s, vin, l_h, c_f, rl, g)
    return i_new, p21 * i + p22 * v + vin * e2


def run_mpc(
    l_h: float,
    c_f: float,
    rl: float,
    g: float,
    vin: float,
    vref: float,
    n: int,
    i0: float = 0.0,
    v0: float | None = None,
    t_s: float = 50e-6,
    k_a_per_v=10.0,
    i_bias_a=6.5,
    i_max_a=40.0,
    trace: bool = False,
):
    """Closed loop: N = 1 MPC on the exact plant (controller model = true plant) for n periods.

    Returns the final (i, v), or with ``trace`` the lists (i[0..n], v[0..n], u[0..n-1]).
    The loop is written out with local variables (a fair, reasonably tuned plain-Python loop).
    """
    a_i, b_i, a_v, p11, p12, p21, p22, e1, e2 = maps(l_h, c_f, rl, g, t_s)
    on_i, off_i, off_v = vin * b_i, vin * e1, vin * e2
    i, v = float(i0), float(vin if v0 is None else v0)
    ti, tv, tu = ([i], [v], []) if trace else (None, None, None)
    for _ in range(n):
        i_on = a_i * i + on_i
        i_off = p11 * i + p12 * v + off_i
        i_pred = i_off if i_off > 0.0 else 0.0
        i_ref = k_a_per_v * (vref - v) + i_bias_a
        i_ref = 0.0 if i_ref < 0.0 else (i_max_a if i_ref > i_max_a else i_ref)
        if (i_ref - i_on) ** 2 < (i_ref - i_pred) ** 2:
            u = 1
            i, v = i_on, a_v * v
        else:
            u = 0
            if i <= 0.0 and v >= vin:
                i, v = 0.0, a_v * v
            elif i_off < 0.0:
                i, v = dcm_finish(i, v, t_s, vin, l_h, c_f, rl, g)
            else:
                i, v = i_off, p21 * i + p22 * v + off_v
        if trace:
            ti.append(i)
            tv.append(v)
            tu.append(u)
    return (ti, tv, tu) if trace else (i, v)
