"""step_pwm on a batch that mixes saturated (0 or 1) and fractional duties (issue #21).

step_pwm has two code paths: every duty fractional (one vectorised ON-then-OFF flow), or a mix
(one-period maps for the saturated ones, the flows for the subset of fractional ones). Each
scenario of a mixed batch must equal the same scenario advanced alone, and both must equal an
independent reference: scipy's solve_ivp of the switched model (docs/paper-notes.md section 2) with the
diode's turn-off as an integration event, and the closed form of the decoupled ON mode.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from boostnet.plant import ModeMaps, PlantParams, step_pwm

from .test_plant import rhs  # the plant ODE written out for solve_ivp (the same oracle)

T = 50e-6

# (L, C, rL, g, Vin, i0, v0, duty): both plants, open circuit, light loads where the diode turns off
SCENARIOS = [
    (10e-3, 0.1, 0.08, 1 / 20, 70.0, 5.0, 90.0, 0.3),
    (10e-3, 0.1, 0.08, 1 / 20, 70.0, 5.0, 90.0, 0.0),
    (10e-3, 100e-6, 0.08, 1 / 20, 70.0, 3.0, 95.0, 1.0),
    (10e-3, 100e-6, 0.08, 1 / 20, 70.0, 3.0, 95.0, 0.55),
    (10e-3, 100e-6, 0.0, 1 / 5, 60.0, 20.0, 100.0, 1.4),  # clipped to 1
    (1e-3, 470e-6, 0.2, 0.0, 48.0, 1.0, 60.0, 0.8),  # open circuit
    (10e-3, 0.1, 0.08, 1 / 200, 70.0, 0.05, 95.0, 0.02),  # diode turns off in the OFF part
    (10e-3, 0.1, 0.08, 1 / 200, 70.0, 0.05, 95.0, -0.3),  # clipped to 0, diode turns off
    (10e-3, 100e-6, 0.08, 1 / 100, 70.0, 0.0, 96.0, 0.0),  # blocked from the start
    (10e-3, 100e-6, 0.08, 1 / 100, 70.0, 0.0, 96.0, 0.01),
    (2e-3, 220e-6, 0.05, 1 / 50, 30.0, 0.4, 45.0, 0.999),
]


def _ivp(mode, x0, tau, args, events=None):
    return solve_ivp(rhs(mode, *args), (0.0, tau), x0, method="DOP853", rtol=1e-12, atol=1e-12, events=events)


def reference_period(l, c, rl, g, vin, i0, v0, duty):
    """One trailing-edge PWM period: ON for d T, then OFF (diode turn-off as an event, then DCM)."""
    d = min(max(duty, 0.0), 1.0)
    args = (l, c, rl, g, vin)
    x = [i0, v0]
    if d > 0:
        # the ON mode is decoupled: closed form
        a = math.exp(-rl * d * T / l)
        x = [a * i0 + (vin * d * T / l if rl == 0 else (1 - a) * vin / rl), math.exp(-g * d * T / c) * v0]
    t_off = (1.0 - d) * T
    if t_off <= 0:
        return x
    if x[0] <= 0 and x[1] >= vin:
        return list(_ivp("dcm", [0.0, x[1]], t_off, args).y[:, -1])

    def zero_current(t, y):
        return y[0]

    zero_current.terminal, zero_current.direction = True, -1
    sol = _ivp("off", x, t_off, args, events=zero_current)
    if sol.status == 1:
        t_star = sol.t_events[0][0]
        return list(_ivp("dcm", [0.0, sol.y_events[0][0][1]], t_off - t_star, args).y[:, -1])
    return list(sol.y[:, -1])


def batch(rows):
    a = np.array(rows, dtype=np.float64)
    p = PlantParams.broadcast(len(a), a[:, 0], a[:, 1], a[:, 2])
    return p, a[:, 3], a[:, 4], a[:, 5], a[:, 6], a[:, 7]


def advance(rows, periods=1, duty_of=None):
    p, g, vin, i, v, duty = batch(rows)
    maps = ModeMaps.build(p, g, T)
    for k in range(periods):
        d = duty if duty_of is None else duty_of(k, duty)
        i, v = step_pwm(i, v, d, vin, maps, p, g, T)
    return i, v


def test_mixed_batch_equals_each_scenario_alone_and_the_reference():
    d = np.array([r[-1] for r in SCENARIOS])
    assert ((d <= 0) | (d >= 1)).any() and ((d > 0) & (d < 1)).any()  # really mixed
    i_b, v_b = advance(SCENARIOS)
    for k, row in enumerate(SCENARIOS):
        i_1, v_1 = advance([row])
        np.testing.assert_allclose(
            [i_b[k], v_b[k]], [i_1[0], v_1[0]], rtol=1e-12, atol=1e-12, err_msg=str(row)
        )
        ref = reference_period(*row)
        np.testing.assert_allclose([i_b[k], v_b[k]], ref, rtol=1e-9, atol=1e-9, err_msg=str(row))
        assert i_b[k] >= 0.0
    assert np.sum(i_b == 0.0) >= 3  # the diode-off cases end in DCM


def test_mixed_batch_over_many_periods_equals_each_alone():
    """200 periods, the duties of the batch changing every period between saturated and fractional."""

    def duty_of(k, d0):
        d = (d0 + 0.37 * k) % 1.3 - 0.1  # sweeps below 0, through (0, 1) and above 1
        d[k % len(d)] = float(k % 2)  # one scenario saturated each period, alternately 0 and 1
        return d

    i_b, v_b = advance(SCENARIOS, periods=200, duty_of=duty_of)
    for k, row in enumerate(SCENARIOS):

        def alone(j, d, k=k):
            return duty_of(j, np.array([r[-1] for r in SCENARIOS]))[k : k + 1]

        i_1, v_1 = advance([row], periods=200, duty_of=alone)
        np.testing.assert_allclose(
            [i_b[k], v_b[k]], [i_1[0], v_1[0]], rtol=1e-10, atol=1e-10, err_msg=str(row)
        )


@pytest.mark.parametrize("k", range(len(SCENARIOS)))
def test_each_duty_path_alone_against_the_reference(k):
    """Each scenario with its duty, inside a batch of copies with the other duty kind beside it."""
    row = SCENARIOS[k]
    other = list(row[:-1]) + [0.5 if row[-1] <= 0 or row[-1] >= 1 else 1.0]
    i_b, v_b = advance([row, other, row])
    ref = reference_period(*row)
    for j in (0, 2):
        np.testing.assert_allclose([i_b[j], v_b[j]], ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose([i_b[1], v_b[1]], reference_period(*other), rtol=1e-9, atol=1e-9)
