"""Switched DC/DC boost converter: exact zero-order-hold flows of each conduction mode.

State x = (i_L, v_C). The corrected model of docs/paper-notes.md section 2 (series resistance
``rl_ohm`` and load kept apart, diode included) has three modes:

* switch ON:                       L di/dt = Vin - rL i,       C dv/dt = -g v
* switch OFF, diode conducting:    L di/dt = Vin - rL i - v,   C dv/dt = i - g v
* switch OFF, i = 0 and v > Vin:   di/dt = 0,                  C dv/dt = -g v   (DCM)

with the load written as a conductance ``g = 1 / R_load`` so an open circuit is g = 0.
Every mode is affine with constant coefficients inside a period, so each flow is evaluated in
closed form (the matrix exponential of the 2x2 system, written with cosh/sinh or cos/sin of the
discriminant), for any interval length and vectorised over a batch of B scenarios, each with its
own parameters. The diode turning off inside an OFF interval is found by a bracketed Newton
search on the closed-form current, then the rest of the interval runs in DCM.

Loads other than a resistor (a constant current ``I`` and a constant power ``P``, the ZIP load of
a DC microgrid) add ``- I - P/v`` to the capacitor's current. ``P/v`` is not affine, so the
simulator linearises it per period about the period's starting voltage v0 (the tangent
``P/v ~ 2P/v0 - (P/v0^2) v``: a conductance ``g - P/v0^2``, negative for a CPL, and a current sink
``j = I + 2P/v0``) and integrates that affine system exactly; the functions below take the sink
``j`` (A, per scenario) as an optional last argument and are the resistor-only code when it is
None. The neglected term is ``P (v - v0)^2 / (v0^2 v)``: second order in the change of v inside
one period (see :func:`zip_tangent`; the error is measured against ``solve_ivp`` in the tests).

Assumption (checked by :func:`check_resolvable`): the LC natural frequency is far below the
switching frequency, so inside one period the current crosses zero at most once; a period's
end-point sign therefore tells whether the diode turned off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

Array = np.ndarray


@dataclass(frozen=True)
class PlantParams:
    """Per-scenario circuit parameters, each an array of shape (B,) (SI units)."""

    l_h: Array
    c_f: Array
    rl_ohm: Array

    @classmethod
    def broadcast(cls, batch: int, l_h, c_f, rl_ohm) -> PlantParams:
        def arr(x):
            return np.broadcast_to(np.asarray(x, dtype=np.float64), (batch,)).copy()

        return cls(arr(l_h), arr(c_f), arr(rl_ohm))

    def take(self, idx) -> PlantParams:
        return PlantParams(self.l_h[idx], self.c_f[idx], self.rl_ohm[idx])

    @property
    def batch(self) -> int:
        return self.l_h.shape[0]


#: The inductor's series resistance: milliohms to ohms in a converter; 1 kOhm already stops any
#: power, and far above it (1e300) the mode maps overflow into warnings and NaN.
MAX_RL_OHM = 1000.0


def validate_params(l_h, c_f, rl_ohm, fs_hz, prefix: str = "plant") -> None:
    """Reject physically meaningless parameters with one clear line."""
    for key, val, ok, allowed in (
        ("l_h", l_h, lambda x: x > 0, "> 0"),
        ("c_f", c_f, lambda x: x > 0, "> 0"),
        ("rl_ohm", rl_ohm, lambda x: (x >= 0) & (x <= MAX_RL_OHM), f"in [0, {MAX_RL_OHM:g}]"),
        ("fs_hz", fs_hz, lambda x: x > 0, "> 0"),
    ):
        try:
            a = np.asarray(val, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"{prefix}.{key}", val, f"a finite number {allowed}") from None
        if isinstance(val, bool) or not np.all(np.isfinite(a)) or not np.all(ok(a)):
            raise ConfigError(f"{prefix}.{key}", val, f"a finite number {allowed}")


def check_resolvable(params: PlantParams, t_s: float) -> None:
    """Refuse plants whose LC ringing is fast against the period (see module docstring)."""
    w0 = 1.0 / np.sqrt(params.l_h * params.c_f)
    if np.any(w0 * t_s > np.pi / 4):
        raise ConfigError(
            "plant.fs_hz",
            1.0 / t_s,
            f"at least {4 * float(np.max(w0)) / np.pi:.0f} Hz "
            "(resonance 1/sqrt(LC) must stay below fs/8 for exact diode turn-off detection)",
        )


def on_coeffs(tau: Array, p: PlantParams, g: Array):
    """Switch ON over tau: i' = a_i i + vin b_i ; v' = a_v v (decoupled)."""
    a = p.rl_ohm / p.l_h
    at = a * tau
    a_i = np.exp(-at)
    # (1 - exp(-a tau)) / a, written with expm1 so rL -> 0 is exact (b_i -> tau / L).
    phi = np.where(at > 1e-12, -np.expm1(-at) / np.where(a > 0, a, 1.0), tau * (1.0 - at / 2.0))
    b_i = phi / p.l_h
    a_v = np.exp(-g * tau / p.c_f)
    return a_i, b_i, a_v


def off_coeffs(tau: Array, p: PlantParams, g: Array):
    """Switch OFF, diode conducting, over tau: x' = P x + vin e (P 2x2, e 2-vector).

    A = [[-rL/L, -1/L], [1/C, -g/C]] and exp(A t) = exp(s t) (cosh I + sinhc (A - s I)),
    s = tr(A)/2, q2 = s^2 - det(A). The equilibrium per volt of Vin is
    (g, 1) / (1 + rL g), so e = (I - P) x_eq.
    """
    return _OffFlow(p, g).coeffs(tau)


class _OffFlow:
    """:func:`off_coeffs` split into what depends on (p, g) only, computed once, and what depends
    on tau: the diode's zero search evaluates the same flow at up to ten instants."""

    def __init__(self, p: PlantParams, g: Array):
        self.p, self.g = p, g
        a = p.rl_ohm / p.l_h
        gc = g / p.c_f
        self.s = -(a + gc) / 2.0
        self.h = h = (a - gc) / 2.0
        self.q2 = q2 = h * h - 1.0 / (p.l_h * p.c_f)
        self.r = np.sqrt(np.abs(q2))
        self.pos = q2 > 0
        self.ve = ve = 1.0 / (1.0 + p.rl_ohm * g)
        self.ie = g * ve

    @staticmethod
    def hyperbolic(q2, r, pos, t):
        """cosh(r t) and sinh(r t)/r for r = sqrt(|q2|), real for either sign of q2."""
        rt = r * t
        # Only the branches present in the batch are evaluated (this sits on the PWM hot path).
        if pos.all():
            ch, sh = np.cosh(rt), np.sinh(rt)
        elif not pos.any():
            ch, sh = np.cos(rt), np.sin(rt)
        else:
            ch = np.where(pos, np.cosh(rt), np.cos(rt))
            sh = np.where(pos, np.sinh(rt), np.sin(rt))
        sh = sh / np.where(r > 0, r, 1.0)
        small = rt < 1e-4
        if small.any():
            # Series where rt is tiny: cancellation-free and correct at q2 = 0 (critical damping).
            q2t2 = q2 * t * t
            ch = np.where(small, 1.0 + q2t2 / 2.0 + q2t2 * q2t2 / 24.0, ch)
            sh = np.where(small, t * (1.0 + q2t2 / 6.0 + q2t2 * q2t2 / 120.0), sh)
        return ch, sh

    def coeffs(self, tau: Array) -> tuple:
        p, h = self.p, self.h
        ch, sh = self.hyperbolic(self.q2, self.r, self.pos, tau)
        es = np.exp(self.s * tau)
        p11 = es * (ch - h * sh)
        p12 = es * (-sh / p.l_h)
        p21 = es * (sh / p.c_f)
        p22 = es * (ch + h * sh)
        ie, ve = self.ie, self.ve
        e1 = ie - (p11 * ie + p12 * ve)
        e2 = ve - (p21 * ie + p22 * ve)
        return p11, p12, p21, p22, e1, e2

    def state(self, t, i0, v0, vin, j=None):
        """The conducting OFF flow from (i0, v0) over t: (i, v), with the load's sink ``j`` if given."""
        p11, p12, p21, p22, e1, e2 = self.coeffs(t)
        i, v = p11 * i0 + p12 * v0 + vin * e1, p21 * i0 + p22 * v0 + vin * e2
        if j is not None:
            f1, f2 = off_sink_coeffs(p11, p12, p21, p22, self.p, self.g)
            i, v = i + j * f1, v + j * f2
        return i, v


def _expm1_ratio(x: Array) -> Array:
    """(1 - exp(-x)) / x, cancellation-free near 0 (1 there); x of either sign."""
    return np.where(np.abs(x) > 1e-12, -np.expm1(-x) / np.where(x != 0, x, 1.0), 1.0 - x / 2.0)


def on_sink_coeff(tau: Array, p: PlantParams, g: Array) -> Array:
    """Switch ON: the capacitor voltage's change per ampere of load sink over tau.

    C v' = -g v - j gives v(tau) = a_v v0 - j (1 - a_v) / g, and (1 - a_v)/g -> tau/C at g = 0.
    """
    return -(tau / p.c_f) * _expm1_ratio(g * tau / p.c_f)


def off_sink_coeffs(p11, p12, p21, p22, p: PlantParams, g: Array) -> tuple[Array, Array]:
    """Switch OFF, diode conducting: the state's change per ampere of load sink, from the same
    exp(A tau) (p11..p22). The equilibrium per ampere drawn is (1, -rL) / (1 + rL g): the inductor
    carries it and the output drops by rL times it; e = (I - P) x_eq as for Vin."""
    ij = 1.0 / (1.0 + p.rl_ohm * g)
    vj = -p.rl_ohm * ij
    return ij - (p11 * ij + p12 * vj), vj - (p21 * ij + p22 * vj)


def zip_tangent(v: Array, g: Array, i_a: Array, p_w: Array) -> tuple[Array, Array]:
    """The ZIP load current ``g v + I + P/v`` linearised at ``v`` (> 0): ``g_eff v + j``.

    Returns (g_eff, j) = (g - P/v^2, I + 2P/v), exact at v; the current's error at v + dv is
    P dv^2 / (v^2 (v + dv)), second order in the change of v inside the period.
    """
    return g - p_w / (v * v), i_a + 2.0 * p_w / v


@dataclass
class ModeMaps:
    """Affine one-period maps of both switch states, for fixed (params, load, period)."""

    on_ai: Array
    on_bi: Array
    on_av: Array
    off: tuple
    #: The OFF coefficients as :func:`off_block`'s table for one period (its row 1; row 0 is never
    #: used at one period). ``off`` are views of row 1, so :meth:`update` keeps both in step.
    table: tuple = ()
    #: Per ampere of load sink j (ZIP loads; None for resistor-only batches): ON (v) and OFF (i, v).
    on_cv: Array | None = None
    off_j: tuple | None = None

    @classmethod
    def build(cls, p: PlantParams, g: Array, t_s: float, sink: bool = False) -> ModeMaps:
        tau = np.full(p.batch, t_s)
        table = tuple(np.stack([x, x]) for x in off_coeffs(tau, p, g))
        off = tuple(x[1] for x in table)
        extra = {}
        if sink:
            extra = dict(on_cv=on_sink_coeff(tau, p, g), off_j=off_sink_coeffs(*off[:4], p, g))
        return cls(*on_coeffs(tau, p, g), off=off, table=table, **extra)

    def update(self, idx: Array, p: PlantParams, g: Array, t_s: float) -> None:
        """Recompute the maps of scenarios ``idx`` (after a load event)."""
        # The coefficients as build() computes them, without its table (called every period for
        # the dynamic rows of a microgrid batch).
        ps, gs = p.take(idx), g[idx]
        tau = np.full(idx.size, t_s)
        self.on_ai[idx], self.on_bi[idx], self.on_av[idx] = on_coeffs(tau, ps, gs)
        off = off_coeffs(tau, ps, gs)
        for full, part in zip(self.off, off):
            full[idx] = part
        if self.on_cv is not None:
            self.on_cv[idx] = on_sink_coeff(tau, ps, gs)
            for full, part in zip(self.off_j, off_sink_coeffs(*off[:4], ps, gs)):
                full[idx] = part

    def predict_on(self, i, v, vin, j=None):
        if j is None:
            return self.on_ai * i + vin * self.on_bi, self.on_av * v
        return self.on_ai * i + vin * self.on_bi, self.on_av * v + j * self.on_cv

    def predict_off(self, i, v, vin, j=None):
        p11, p12, p21, p22, e1, e2 = self.off
        if j is None:
            return p11 * i + p12 * v + vin * e1, p21 * i + p22 * v + vin * e2
        f1, f2 = self.off_j
        return p11 * i + p12 * v + vin * e1 + j * f1, p21 * i + p22 * v + vin * e2 + j * f2


def _off_state(t, i0, v0, vin, p, g, j=None):
    """The conducting OFF flow from (i0, v0) over t: (i, v), with the load's sink ``j`` if given."""
    return _OffFlow(p, g).state(t, i0, v0, vin, j)


def _zero_crossing(i0, v0, tau, vin, p: PlantParams, g, j=None):
    """OFF interval in which the diode turns off: the time t of the current's zero and the
    capacitor voltage v_star there (t = 0, v_star = v0 where the diode is blocked at the start).

    All arguments are the subset's arrays. Needs one zero at most inside ``tau`` (w0 tau <= pi/4).
    """
    # Already blocked at the start: no current and output above input.
    t_lo = np.zeros_like(tau)
    t_hi = tau.copy()
    blocked = (i0 <= 0.0) & (v0 >= vin)
    flow = _OffFlow(p, g)
    i_hi = flow.state(tau, i0, v0, vin, j)[0]
    # Secant first guess, then bracketed Newton (the current is smooth and nearly linear).
    denom = i0 - i_hi
    t = np.where(blocked, 0.0, np.clip(tau * i0 / np.where(denom > 0, denom, 1.0), 0.0, tau))
    for _ in range(8):
        it, vt = flow.state(t, i0, v0, vin, j)
        t_lo = np.where(it > 0, t, t_lo)
        t_hi = np.where(it <= 0, t, t_hi)
        didt = (vin - p.rl_ohm * it - vt) / p.l_h
        step = np.where(didt < 0, it / np.where(didt < 0, didt, -1.0), 0.0)
        t_new = t - step
        bad = (t_new < t_lo) | (t_new > t_hi) | (didt >= 0)
        t = np.where(blocked, 0.0, np.where(bad, 0.5 * (t_lo + t_hi), t_new))
        if not bad.any() and np.all(np.abs(step) <= 1e-13 * tau):
            break  # Newton has converged to rounding everywhere
    v_star = np.where(blocked, v0, flow.state(t, i0, v0, vin, j)[1])
    return t, v_star


def _dcm_finish(i0, v0, tau, vin, p: PlantParams, g, j=None):
    """OFF interval in which the diode turns off: find the zero of i(t), then decay in DCM.

    All arguments are the subset's arrays. Returns (i_end, v_end) with i_end = 0.
    """
    t, v_star = _zero_crossing(i0, v0, tau, vin, p, g, j)
    v_end = v_star * np.exp(-g * (tau - t) / p.c_f)
    if j is not None:
        v_end = v_end + j * on_sink_coeff(tau - t, p, g)
    return np.zeros_like(v_end), v_end


def max_block_periods(p: PlantParams, t_s: float) -> int:
    """The longest OFF block, in whole periods, inside which the current has one extremum at most
    (w0 n T <= pi/4), so that its end points tell whether it dipped below zero."""
    w0 = float(np.max(1.0 / np.sqrt(p.l_h * p.c_f)))
    return max(1, int(np.floor(np.pi / 4 / (w0 * t_s))))


def off_table(n_periods: int, p: PlantParams, g: Array, t_s: float) -> tuple:
    """:func:`off_coeffs` at every period boundary k T, k = 0..n_periods: six arrays (n+1, B)."""
    tau = np.arange(n_periods + 1)[:, None] * t_s + np.zeros(p.batch)
    pp = PlantParams(*(np.broadcast_to(x, tau.shape) for x in (p.l_h, p.c_f, p.rl_ohm)))
    return off_coeffs(tau, pp, np.broadcast_to(g, tau.shape))


def off_current(i, v, vin, maps: ModeMaps):
    """The inductor current at the end of one OFF period, diode included: :func:`off_block`'s
    current at one period, bit for bit, without the zero search that only its voltage needs.
    A period that starts blocked, or whose conducting end current would be negative, ends at 0."""
    p11, p12, _, _, e1, _ = maps.off
    i_new = p11 * i + p12 * v + vin * e1
    dcm = (i_new < 0.0) | ((i <= 0.0) & (v >= vin))
    return np.where(dcm, 0.0, i_new)


def off_block(i, v, n_periods: int, vin, table, p: PlantParams, g, t_s: float):
    """Switch OFF for ``n_periods`` whole periods from a period boundary, in closed form: the
    plant's one-period steps (:func:`step_switch` with u = 0) composed, diode included.

    i, v: arrays of shape (B,) or (M, B); vin, g and ``p`` per scenario (B,); ``table`` is
    :func:`off_table` of at least ``n_periods``. Needs n_periods <= :func:`max_block_periods`.
    Conducting throughout, the block is one affine map. Otherwise, as the plant does: the period
    whose end current would be negative ends in DCM (the plant's own zero search); the diode is
    then examined at each period boundary, blocked while v >= Vin, and the first boundary with
    v < Vin starts conduction again from i = 0 (no second zero: one extremum per block).
    """
    n = n_periods
    p11, p12, p21, p22, e1, e2 = (x[n] for x in table)
    i_new = p11 * i + p12 * v + vin * e1
    v_new = p21 * i + p22 * v + vin * e2
    blocked = (i <= 0.0) & (v >= vin)
    suspect = blocked | (i_new < 0.0)
    if n > 1:
        # The conducting solution has one extremum at most: a dip below zero at an inner boundary
        # shows as a minimum inside (slope negative at the start, positive at the end). One period
        # has no inner boundary, and the plant itself looks at the end current only.
        suspect |= (vin - p.rl_ohm * i - v < 0.0) & (vin - p.rl_ohm * i_new - v_new > 0.0)
    if not suspect.any():
        return i_new, v_new
    shape = i_new.shape
    cols = shape[-1]
    i_new, v_new = i_new.reshape(-1, cols), v_new.reshape(-1, cols)
    r, c = np.nonzero(suspect.reshape(-1, cols))
    i0 = np.broadcast_to(i, shape).reshape(-1, cols)[r, c]
    v0 = np.broadcast_to(v, shape).reshape(-1, cols)[r, c]
    vs, gs = vin[c], g[c]
    # The conducting current at every boundary k = 1..n; the first negative one ends period k in DCM.
    ik = table[0][1 : n + 1, c] * i0 + table[1][1 : n + 1, c] * v0 + vs * table[4][1 : n + 1, c]
    neg = ik < 0.0
    neg[0] |= blocked.reshape(-1, cols)[r, c]
    hit = neg.any(axis=0)
    if not hit.any():
        return i_new.reshape(shape), v_new.reshape(shape)
    r, c, i0, v0, vs, gs = r[hit], c[hit], i0[hit], v0[hit], vs[hit], gs[hit]
    k = np.argmax(neg[:, hit], axis=0) + 1  # the period (1..n) that ends in DCM
    km = k - 1
    i_s = np.where(km > 0, table[0][km, c] * i0 + table[1][km, c] * v0 + vs * table[4][km, c], i0)
    v_s = np.where(km > 0, table[2][km, c] * i0 + table[3][km, c] * v0 + vs * table[5][km, c], v0)
    ps = p.take(c)
    _, v_k = _dcm_finish(i_s, v_s, np.full(c.size, t_s), vs, ps, gs)
    # Blocked at boundary k + j while v >= Vin: v(k + j) = v_k exp(-g j T / C).
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hit = np.where(gs > 0, ps.c_f / np.where(gs > 0, gs, 1.0) * np.log(v_k / vs), np.inf)
    j = np.where(v_k < vs, 0, np.floor(np.minimum(t_hit / t_s, n)) + 1).astype(np.int64)
    b = np.minimum(k + j, n)  # the boundary where conduction starts again (n: never inside the block)
    v_b = v_k * np.exp(-gs * ((b - k) * t_s) / ps.c_f)
    i_end, v_end = np.zeros(c.size), v_b
    re = b < n
    if re.any():
        q = n - b[re]
        cr, vr = c[re], v_b[re]
        i_end[re] = table[1][q, cr] * vr + vs[re] * table[4][q, cr]
        v_end[re] = table[3][q, cr] * vr + vs[re] * table[5][q, cr]
    i_new[r, c], v_new[r, c] = i_end, v_end
    return i_new.reshape(shape), v_new.reshape(shape)


def step_switch(i, v, u, vin, maps: ModeMaps, p: PlantParams, g, t_s: float, j=None):
    """Advance one period with the switch held at u in {0, 1} (finite-control-set control).

    ``j``: the load's current sink per scenario (ZIP loads; ``maps`` built with ``sink=True``)."""
    on = u > 0.5
    n_on = np.count_nonzero(on)
    # Where every row takes one branch (a batch of one always does) only that branch is evaluated:
    # the same values as the general case, in half the array operations.
    if n_on == on.size:
        return maps.predict_on(i, v, vin, j)
    i_off, v_off = maps.predict_off(i, v, vin, j)
    # Diode already blocked at the period start: the capacitor just discharges into the load.
    if n_on:
        i_on, v_on = maps.predict_on(i, v, vin, j)
        i_new, v_new = np.where(on, i_on, i_off), np.where(on, v_on, v_off)
        off = ~on
        blocked = off & (i <= 0.0) & (v >= vin)
    else:
        v_on, i_new, v_new = None, i_off, v_off
        blocked = (i <= 0.0) & (v >= vin)
    if blocked.any():
        if v_on is None:
            v_on = maps.predict_on(i, v, vin, j)[1]
        i_new = np.where(blocked, 0.0, i_new)
        v_new = np.where(blocked, v_on, v_new)
    dcm = (off & ~blocked & (i_off < 0.0)) if n_on else (~blocked & (i_off < 0.0))
    if dcm.any():
        idx = np.flatnonzero(dcm)
        i_new[idx], v_new[idx] = _dcm_finish(
            i[idx],
            v[idx],
            np.full(idx.size, t_s),
            vin[idx],
            p.take(idx),
            g[idx],
            None if j is None else j[idx],
        )
    return i_new, v_new


def flow_off(i, v, tau, vin, p: PlantParams, g, j=None):
    """OFF interval of arbitrary length tau per scenario, diode turn-off included."""
    i_new, v_new = _off_state(tau, i, v, vin, p, g, j)
    dcm = (tau > 0) & ((i_new < 0.0) | ((i <= 0.0) & (v >= vin)))
    if dcm.any():
        idx = np.flatnonzero(dcm)
        js = None if j is None else j[idx]
        i_new[idx], v_new[idx] = _dcm_finish(i[idx], v[idx], tau[idx], vin[idx], p.take(idx), g[idx], js)
    return i_new, v_new


def flow_on(i, v, tau, vin, p: PlantParams, g, j=None):
    a_i, b_i, a_v = on_coeffs(tau, p, g)
    if j is None:
        return a_i * i + vin * b_i, a_v * v
    return a_i * i + vin * b_i, a_v * v + j * on_sink_coeff(tau, p, g)


def step_pwm(i, v, duty, vin, maps: ModeMaps, p: PlantParams, g, t_s: float, j=None):
    """Advance one period of trailing-edge PWM: ON for duty*T, then OFF for (1-duty)*T.

    The switching instant inside the period is exact (each mode's flow is evaluated for its
    own interval length); duty 0 and 1 fall back on the precomputed one-period maps.
    """
    d = np.clip(duty, 0.0, 1.0)
    full_on = d >= 1.0
    full_off = d <= 0.0
    frac = ~(full_on | full_off)
    if frac.all():
        tau_on = d * t_s
        i_m, v_m = flow_on(i, v, tau_on, vin, p, g, j)
        return flow_off(i_m, v_m, t_s - tau_on, vin, p, g, j)
    i_new, v_new = step_switch(i, v, full_on.astype(np.float64), vin, maps, p, g, t_s, j)
    if frac.any():
        idx = np.flatnonzero(frac)
        ps, gs, vs = p.take(idx), g[idx], vin[idx]
        js = None if j is None else j[idx]
        tau_on = d[idx] * t_s
        i_m, v_m = flow_on(i[idx], v[idx], tau_on, vs, ps, gs, js)
        i_new[idx], v_new[idx] = flow_off(i_m, v_m, t_s - tau_on, vs, ps, gs, js)
    return i_new, v_new


def averaged_steady_state_v(vin_v, duty, rl_ohm, r_load_ohm):
    """Closed-form CCM steady state of the averaged model: Vin (1-D) / ((1-D)^2 + rL/R)."""
    dp = 1.0 - np.asarray(duty, dtype=np.float64)
    return vin_v * dp / (dp * dp + rl_ohm / r_load_ohm)
