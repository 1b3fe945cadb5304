"""The plant against independent oracles: scipy's ODE solver and the averaged model."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from boostnet.controllers import FixedDuty
from boostnet.plant import (
    ModeMaps,
    PlantParams,
    averaged_steady_state_v,
    flow_off,
    flow_on,
    step_pwm,
    step_switch,
)
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate

T = 50e-6
RTOL = 1e-9


def rhs(mode, l, c, rl, g, vin):
    def f(t, x):
        i, v = x
        if mode == "on":
            return [(vin - rl * i) / l, -g * v / c]
        if mode == "dcm":
            return [0.0, -g * v / c]
        return [(vin - rl * i - v) / l, (i - g * v) / c]

    return f


def ivp(mode, x0, tau, *args, events=None):
    return solve_ivp(rhs(mode, *args), (0, tau), x0, method="DOP853", rtol=1e-12, atol=1e-12, events=events)


def ref_period(i0, v0, duty, tau_total, l, c, rl, g, vin):
    """Reference switched trajectory with scipy: ON part, OFF part with diode turn-off event."""
    x = [i0, v0]
    t_on = duty * tau_total
    if t_on > 0:
        x = list(ivp("on", x, t_on, l, c, rl, g, vin).y[:, -1])
    t_off = tau_total - t_on
    if t_off <= 0:
        return x
    if x[0] <= 0 and x[1] >= vin:
        return list(ivp("dcm", [0.0, x[1]], t_off, l, c, rl, g, vin).y[:, -1])
    ev = lambda t, y: y[0]  # noqa: E731
    ev.terminal, ev.direction = True, -1
    sol = ivp("off", x, t_off, l, c, rl, g, vin, events=ev)
    if sol.status == 1:
        t_star = sol.t_events[0][0]
        return list(ivp("dcm", [0.0, sol.y_events[0][0][1]], t_off - t_star, l, c, rl, g, vin).y[:, -1])
    return list(sol.y[:, -1])


CASES = [  # l, c, rl, g, vin, i0, v0
    (10e-3, 0.1, 0.08, 1 / 20, 70.0, 5.0, 90.0),
    (10e-3, 100e-6, 0.08, 1 / 20, 70.0, 3.0, 95.0),
    (10e-3, 100e-6, 0.0, 1 / 5, 60.0, 20.0, 100.0),
    (1e-3, 470e-6, 0.2, 0.0, 48.0, 1.0, 60.0),  # open circuit
    (10e-3, 0.1, 0.08, 1 / 200, 70.0, 0.05, 95.0),  # light load: diode turns off
]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("tau", [T, 7e-6, 1e-3])
def test_each_mode_matches_solve_ivp(case, tau):
    l, c, rl, g, vin, i0, v0 = case
    p = PlantParams.broadcast(1, l, c, rl)
    ga, va, ta = np.array([g]), np.array([vin]), np.array([tau])
    i_on, v_on = flow_on(np.array([i0]), np.array([v0]), ta, va, p, ga)
    ref = ivp("on", [i0, v0], tau, l, c, rl, g, vin).y[:, -1]
    np.testing.assert_allclose([i_on[0], v_on[0]], ref, rtol=RTOL, atol=1e-9)
    # OFF including a possible diode turn-off inside the interval (DCM).
    i_off, v_off = flow_off(np.array([i0]), np.array([v0]), ta, va, p, ga)
    ref = ref_period(i0, v0, 0.0, tau, l, c, rl, g, vin)
    np.testing.assert_allclose([i_off[0], v_off[0]], ref, rtol=RTOL, atol=1e-9)
    assert i_off[0] >= 0.0


def test_diode_turn_off_is_exercised():
    l, c, rl, g, vin, i0, v0 = CASES[-1]
    p = PlantParams.broadcast(1, l, c, rl)
    _, v = flow_off(np.array([i0]), np.array([v0]), np.array([T]), np.array([vin]), p, np.array([g]))
    # Without the diode the current would reverse within the period.
    sol = ivp("off", [i0, v0], T, l, c, rl, g, vin)
    assert sol.y[0, -1] < 0
    assert np.isclose(v[0], ref_period(i0, v0, 0.0, T, l, c, rl, g, vin)[1], rtol=RTOL)


@pytest.mark.parametrize("duty", [0.0, 0.13, 0.5, 0.87, 1.0])
@pytest.mark.parametrize("case", CASES)
def test_pwm_period_switching_instant_exact(case, duty):
    l, c, rl, g, vin, i0, v0 = case
    p = PlantParams.broadcast(1, l, c, rl)
    ga, va = np.array([g]), np.array([vin])
    maps = ModeMaps.build(p, ga, T)
    i1, v1 = step_pwm(np.array([i0]), np.array([v0]), np.array([duty]), va, maps, p, ga, T)
    ref = ref_period(i0, v0, duty, T, l, c, rl, g, vin)
    np.testing.assert_allclose([i1[0], v1[0]], ref, rtol=RTOL, atol=1e-9)


def test_switch_step_equals_pwm_at_integer_duty():
    l, c, rl, g, vin, i0, v0 = CASES[0]
    p = PlantParams.broadcast(2, l, c, rl)
    ga, va = np.full(2, g), np.full(2, vin)
    maps = ModeMaps.build(p, ga, T)
    u = np.array([0.0, 1.0])
    a = step_switch(np.full(2, i0), np.full(2, v0), u, va, maps, p, ga, T)
    b = step_pwm(np.full(2, i0), np.full(2, v0), u, va, maps, p, ga, T)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_fixed_duty_settles_at_averaged_steady_state():
    # Paper plant (100 mF): the voltage ripple is mV, so the period-boundary samples are the
    # period average to well under 0.1 %; 2 s lets the LC transient (decay ~4.5 1/s) die out.
    cases = [(0.3, 20.0), (0.5, 10.0), (0.2, 40.0)]
    scs = [
        parse_scenario(dict(name=f"fd{j}", duration_s=2.0, vref_v=[[0, 95.0]], load_ohm=[[0, r]]))
        for j, (_, r) in enumerate(cases)
    ]
    model = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=20000.0)
    duty = FixedDuty(0.0)
    duty.duty = np.array([d for d, _ in cases])  # one batch, a duty per scenario
    res = simulate(scs, duty, model)
    for b, (duty, r_load) in enumerate(cases):
        v_end = np.mean(res.vc_v[-2000:, b])  # average over the last 0.1 s
        expected = averaged_steady_state_v(70.0, duty, 0.08, r_load)
        assert abs(v_end - expected) / expected < 0.01, (duty, r_load, v_end, expected)


def test_dcm_current_never_negative_and_matches_dcm_average():
    # Light load (~20 W), duty 0.2: K = 2L/(R T) = 0.089 < D (1-D)^2 = 0.128, so the converter
    # runs in discontinuous conduction; ideal averaged DCM ratio M = (1 + sqrt(1 + 4 D^2 / K)) / 2.
    l_h, r_load, duty, t_s = 1e-3, 450.0, 0.2, 50e-6
    sc = parse_scenario(dict(name="dcm", duration_s=0.25, vref_v=[[0, 95.0]], load_ohm=[[0, r_load]]))
    model = dict(l_h=l_h, c_f=100e-6, rl_ohm=0.08, fs_hz=1 / t_s)
    res = simulate([sc], FixedDuty(duty), model)
    il = res.il_a[:, 0]
    assert np.all(il >= 0.0)
    assert np.mean(il[-1000:] == 0.0) > 0.99  # every late period ends with the diode blocked
    k = 2 * l_h / (r_load * t_s)
    m = (1 + np.sqrt(1 + 4 * duty**2 / k)) / 2
    assert abs(np.mean(res.vc_v[-1000:, 0]) - 70.0 * m) / (70.0 * m) < 0.02


def test_batched_equals_one_by_one():
    from boostnet.controllers import MPC

    scs = [
        parse_scenario(
            dict(name="a", duration_s=0.03, vref_v=[[0, 95.0]], load_ohm=[[0, 20.0], [0.01, 10.0]])
        ),
        parse_scenario(
            dict(name="b", duration_s=0.03, vref_v=[[0, 100.0]], load_ohm=[[0, 50.0]], plant={"l_h": 0.012})
        ),
        parse_scenario(
            dict(
                name="c",
                duration_s=0.02,
                vref_v=[[0, 90.0]],
                load_ohm=[[0, 0.5e9]],
                vin_v=[[0, 70.0], [0.01, 60.0]],
            )
        ),
    ]
    model = dict(l_h=10e-3, c_f=100e-6, rl_ohm=0.08, fs_hz=20000.0)
    for ctrl in (MPC, lambda: FixedDuty(0.4)):
        batch = simulate(scs, ctrl(), model)
        for b, sc in enumerate(scs):
            one = simulate([sc], ctrl(), model)
            n = one.n_steps[0] + 1
            np.testing.assert_array_equal(batch.vc_v[:n, b], one.vc_v[:, 0])
            np.testing.assert_array_equal(batch.il_a[:n, b], one.il_a[:, 0])
            np.testing.assert_array_equal(batch.s[:n, b], one.s[:, 0])


@pytest.mark.parametrize("c_f", [0.1, 1e-4])
def test_off_block_is_the_plants_one_period_steps_composed(c_f):
    """The m-period OFF map of the long-horizon MPC against the plant itself: m calls of
    step_switch(u = 0), on states in CCM, crossing into DCM, blocked, and conducting again."""
    from boostnet.plant import max_block_periods, off_block, off_current, off_table

    rng = np.random.default_rng(0)
    b = 20000
    p = PlantParams.broadcast(b, 0.01, c_f, 0.08)
    g = 1.0 / rng.choice([np.inf, 200.0, 20.0, 6.0, 2.0], b)
    vin = rng.uniform(60.0, 80.0, b)
    i = np.where(rng.random(b) < 0.3, 0.0, rng.uniform(0.0, 45.0, b))
    v = np.where(rng.random(b) < 0.2, vin, rng.uniform(60.0, 130.0, b))
    maps = ModeMaps.build(p, g, T)
    n_max = max_block_periods(p, T)
    assert n_max == (496 if c_f == 0.1 else 15)  # floor(pi / 4 / (w0 T))
    for n in sorted({1, 3, 20, min(n_max, 200)} - {m for m in (20, 200) if m > n_max}):
        ii, vv = i.copy(), v.copy()
        for _ in range(n):
            ii, vv = step_switch(ii, vv, np.zeros(b), vin, maps, p, g, T)
        ib, vb = off_block(i, v, n, vin, off_table(n, p, g, T), p, g, T)
        assert 0.05 < np.mean(ii == 0.0) < 0.9  # DCM is well represented
        assert np.all(np.abs(ib - ii) <= 1e-11 * np.maximum(1.0, np.abs(ii)))
        assert np.all(np.abs(vb - vv) <= 1e-11 * np.abs(vv))
        if n == 1:  # one period: the plant's own arithmetic
            assert np.array_equal(ib, ii) and np.array_equal(vb, vv)
        if n == 1:  # off_current: the same current bit for bit, NaN states included
            bad = rng.random(b) < 0.01
            i_nan = np.where(bad, np.nan, i)
            ref = off_block(i_nan, v, 1, vin, maps.table, p, g, T)[0]
            np.testing.assert_array_equal(off_current(i_nan, v, vin, maps), ref)
