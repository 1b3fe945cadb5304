"""PI controllers of the boost converter: the paper's gains as printed, and a tuned cascade.

Both are PWM controllers (``pwm = True``): ``decide`` returns a duty cycle in [0, d_max] per
scenario, applied as trailing-edge PWM over the next switching period (the plant resolves the
switching instant exactly). Both are vectorised over the batch: every gain may be a scalar or an
array of shape (B,) (one gain set per scenario, which is how :mod:`boostnet.tuning` evaluates many
candidates in one simulation), and all state is arrays of shape (B,), allocated in ``reset``.

Discretisation (both controllers, sample period T = ``ctx.t_s``): at sample k the output is
computed from the integrator state accumulated over samples 0..k-1 (forward Euler,
``x(k+1) = x(k) + T e(k)``), so the duty applied in period k depends only on measurements up to k.

Anti-windup is *clamping* (conditional integration) in both controllers: at sample k the
integrator is updated only if the unsaturated output lies inside its limits, or if the error
would drive it back out of saturation (integration is frozen exactly while the output saturates
in the direction of the error).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .base import ControlContext, Controller


def _gain(x, key: str, positive: bool = False):
    """A gain: a finite scalar or array (>= 0, or > 0 with ``positive``); floats kept as-is."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.asarray(np.nan)
    ok = (
        not isinstance(x, (bool, str))
        and np.all(np.isfinite(a))
        and (np.all(a > 0) if positive else np.all(a >= 0))
    )
    if not ok or a.ndim > 1:
        raise ConfigError(
            key,
            x,
            "a finite number "
            + ("> 0" if positive else ">= 0")
            + " (or a 1-D array of them, one per scenario)",
        )
    return float(a) if a.ndim == 0 else a.copy()


def _check_batch(gains: dict, batch: int) -> None:
    for key, g in gains.items():
        if isinstance(g, np.ndarray) and g.shape != (batch,):
            raise ConfigError(
                key,
                f"array of shape {g.shape}",
                f"a scalar or an array of shape ({batch},) (one per scenario)",
            )


def _clamped_update(x, e, u, lo, hi, t_s):
    """Integrator x after sample k under clamping: frozen where u saturates in e's direction."""
    windup = ((u > hi) & (e > 0)) | ((u < lo) & (e < 0))
    return np.where(windup, x, x + t_s * e)


class PIPaper(Controller):
    """The paper's PI gains (Table II: Kp = 0.054, Ki = 8.86) as a single-loop duty-cycle PI.

    Structure (the plainest reading of the paper, which names the gains but not the loop)::

        e(k)    = Vref(k) - v(k)                       [V]
        u(k)    = kp e(k) + ki x(k)                    (x = integral of e, V s)
        d(k)    = clip(u(k), 0, d_max)                 duty of period k
        x(k+1)  = x(k) + T e(k)   unless u(k) > d_max and e(k) > 0, or u(k) < 0 and e(k) < 0

    i.e. clamping anti-windup: the integrator is frozen while the duty saturates in the direction
    of the error. There is no current loop and no current limit.

    Measured on the paper's plant (L = 10 mH, rL = 80 mOhm, 20 kHz, Vin 70 V, Vref 95 V) with the
    project's exact simulator; tests/test_pi.py asserts these numbers:

    * C = 100 mF: the start-up error saturates the duty at d_max for ~0.2 s; the inductor
      current climbs to ~609 A and the output overshoots to 235.4 V (t = 0.213 s), then decays
      through the load (RC = 2 s) and ends up in a relaxation limit cycle of ~93.3-102.8 V
      (period ~0.25 s, seen on a 4 s run). It never settles in the 2 % band: after 0.8 s the
      output is still at 175.5 V (paper_normal), 167.0 V (paper_load_disconnect),
      151.1 V (paper_load_double); the load events do not change the 235.4 V peak.
    * C = 100 uF: a relaxation oscillation from ~11-28 V up to 750-996 V (duty alternating
      between 0 and d_max); never settles; the peak stays below the simulator's 1e4 V
      divergence bound, so the runs are not flagged as diverged.

    Runs that do leave the simulator's valid range are recorded as diverged
    (``simulate(..., on_diverge='record')``), never raised, so the behaviour stays measurable.
    """

    name = "pi_paper"
    pwm = True

    def __init__(self, kp: float = 0.054, ki: float = 8.86, d_max: float = 0.95):
        self.kp = _gain(kp, "kp")
        self.ki = _gain(ki, "ki")
        if not (0.0 < float(d_max) <= 1.0):
            raise ConfigError("d_max", d_max, "a number in (0, 1]")
        self.d_max = float(d_max)
        self.x = np.zeros(0)

    def reset(self, ctx: ControlContext) -> None:
        _check_batch({"kp": self.kp, "ki": self.ki}, ctx.batch)
        self.x = np.zeros(ctx.batch)

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        e = vref_v - vc_v
        u = self.kp * e + self.ki * self.x
        # A NaN measurement (diverged scenario parked by the simulator) must not poison the state.
        e_int = np.where(np.isfinite(e), e, 0.0)
        self.x = _clamped_update(self.x, e_int, u, 0.0, self.d_max, ctx.t_s)
        return np.clip(np.nan_to_num(u, nan=0.0), 0.0, self.d_max)


class PICascade(Controller):
    """Cascaded PI: outer voltage loop -> current reference -> inner current loop -> duty.

    Structure (T = ``ctx.t_s``, everything per scenario)::

        e_v    = Vref - v
        u_v    = kp_v e_v + ki_v x_v                  [A]   unsaturated current reference
        i_ref  = clip(u_v, 0, i_max_a)                       the MPC's current limit (fair comparison)
        e_i    = i_ref - i_L
        d_ff   = 1 - Vin / max(v, Vin)                       averaged-model duty that holds di/dt = 0
        u_i    = d_ff + kp_i e_i + ki_i x_i                  [-]
        duty   = clip(u_i, 0, d_max)

    The feed-forward ``d_ff`` (``Vin`` = ``ctx.vin_v``, a measured input) makes the inner plant
    from the duty correction to the current ~ v / (L s), so ``kp_i ~ w_i L / Vref`` sets its
    bandwidth and the inner integrator only corrects model error (the rL i drop, DCM).

    Anti-windup: clamping (conditional integration) on both loops:

    * outer: ``x_v`` is frozen while ``u_v`` is outside [0, i_max_a] in the direction of ``e_v``,
      and also while the duty saturates in that direction (the current reference is then not
      being followed, so integrating would wind up through the inner loop);
    * inner: ``x_i`` is frozen while ``u_i`` is outside [0, d_max] in the direction of ``e_i``.

    Why clamping rather than back-calculation: every start-up of the paper's scenarios is a
    long current-limited phase (~80 ms at 40 A against an outer time constant of a few ms),
    with a voltage error of up to 25 V. Clamping keeps the integrator at its pre-saturation value
    (0 at start-up), so the loop leaves the current limit with no stored windup and the
    approach to Vref is governed by the proportional gain alone, which is what keeps overshoot
    small without a current-reference feed-forward. Back-calculation would instead drive x_v
    towards (i_max - kp_v e_v) / ki_v - strongly negative while e_v is large - with a tracking
    time constant as a third tuning parameter per loop; it pays off when saturation is brief and
    the integrator should follow the saturated output, which is not the case here. Clamping has
    no parameter, is exact at the limits, and is bounded: while saturated the integrator does
    not move, so its state is bounded by what it accumulated while linear.
    """

    name = "pi_tuned"
    pwm = True

    def __init__(self, kp_v, ki_v, kp_i, ki_i, i_max_a: float = 40.0, d_max: float = 0.95):
        self.kp_v = _gain(kp_v, "kp_v", positive=True)
        self.ki_v = _gain(ki_v, "ki_v")
        self.kp_i = _gain(kp_i, "kp_i", positive=True)
        self.ki_i = _gain(ki_i, "ki_i")
        if not (np.isfinite(float(i_max_a)) and float(i_max_a) > 0):
            raise ConfigError("i_max_a", i_max_a, "a finite number > 0")
        if not (0.0 < float(d_max) <= 1.0):
            raise ConfigError("d_max", d_max, "a number in (0, 1]")
        self.i_max_a, self.d_max = float(i_max_a), float(d_max)
        self.x_v = np.zeros(0)
        self.x_i = np.zeros(0)

    def gains(self) -> dict:
        return {"kp_v": self.kp_v, "ki_v": self.ki_v, "kp_i": self.kp_i, "ki_i": self.ki_i}

    def reset(self, ctx: ControlContext) -> None:
        _check_batch(self.gains(), ctx.batch)
        self.x_v = np.zeros(ctx.batch)
        self.x_i = np.zeros(ctx.batch)

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        ok = np.isfinite(vc_v) & np.isfinite(il_a)
        v = np.where(ok, vc_v, vref_v)
        i = np.where(ok, il_a, 0.0)
        vin = ctx.vin_v
        # Outer voltage loop -> current reference.
        e_v = vref_v - v
        u_v = self.kp_v * e_v + self.ki_v * self.x_v
        i_ref = np.clip(u_v, 0.0, self.i_max_a)
        # Inner current loop with the averaged-model feed-forward.
        e_i = i_ref - i
        d_ff = 1.0 - vin / np.maximum(v, vin)
        u_i = d_ff + self.kp_i * e_i + self.ki_i * self.x_i
        duty = np.clip(u_i, 0.0, self.d_max)
        # Clamping anti-windup on both loops.
        self.x_i = _clamped_update(self.x_i, e_i, u_i, 0.0, self.d_max, ctx.t_s)
        inner_sat = ((u_i > self.d_max) & (e_v > 0)) | ((u_i < 0.0) & (e_v < 0))
        x_v = _clamped_update(self.x_v, e_v, u_v, 0.0, self.i_max_a, ctx.t_s)
        self.x_v = np.where(inner_sat, self.x_v, x_v)
        return duty
