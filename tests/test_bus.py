"""Two boost converters on one DC bus (boostnet.bus) against independent oracles.

(a) Open loop (FixedDuty on both converters, CCM) against scipy's ``solve_ivp`` (DOP853, rtol =
atol = 1e-12) of the coupled nonlinear 4-state system, the bus node solved inside the right-hand
side (the quadratic's higher root), one PWM sub-interval at a time. The simulator holds the other
converter's voltage at its period-start value and linearises its own cable current there (the
splitting of boostnet/dcbus.py's docstring). Tolerances, in the energy norm
``W(e) = sqrt(sum_k L_k e_i,k^2 + C_k e_v,k^2)``:

* Local error of one period, from the simulator's own state: the oracle integrates the true plant
  from it, with extra states ``q_k = int eps_k / C_k dt``, ``y_k = int (1 - u_k) q_k / L_k dt`` and
  ``z_k = int eps_k^2 / C_k dt``, ``eps_k`` the current the simulator's model of that period
  neglects (true cable current minus ``g_k v_k + j_k``, the model recomputed here from the
  docstring's formulas). The model is affine and, with ``g_k >= 0`` (checked), dissipative in W, so
  ``W(delta) <= int W(0, eps/C) dt <= b = sqrt(T sum_k z_k)`` (Cauchy-Schwarz); checked, plus the
  oracle's own error ``nu = 10 rtol W(x)``. To first order ``delta = (-y, q)`` (the docstring's
  formula); checked: ``W(delta - (-y, q)) <= eta b + nu`` with ``eta = T * rate`` (rate: the fastest
  of 1/sqrt(LC), rL/L, g/C and the coupling 1/(r_k r_o D C_k)), and the same with ``eps`` replaced
  by its coupling part alone, ``c_ko (v_o(t) - v_o0)`` (``c_ko = d io_k / d v_o = -1/(r_k r_o D)``,
  the bus equation differentiated here): the local error is the other converter's voltage held,
  and nothing else (a linearisation the test and the simulator both got wrong would show here).
* Global error at every sample: the true plant is incrementally passive in W while the load's
  incremental conductance ``1/R - P/v_b^2 >= 0`` (checked along both runs; the cable network's
  Jacobian is then positive semi-definite, the PWM pattern is the same for both and the diodes
  conduct), so ``W(e_n) <= B_n = sum_{m<n} (b_m + nu_m)``; checked at every n, and reported in
  volts (``|e_v,k| <= B / sqrt(C_k)``).

Three buses in one batch: C = 10/15 mF (coupling number T/(C (r_1 + r_2)) = 0.038, near the
simulator's limit of 0.05) with a resistor step and with a ZIP load (R + I + a CPL step), and the
paper's C = 0.1 F (0.004) with a CPL. A mutant (the bus voltage held over the period, i.e. the
converter sees only its cable) fails the local checks.

(b) Two identical converters with identical cables and droop give bit-identical rows.
(c) Two MPCs with droop share the load as droop predicts, up to the MPC's own output resistance
(derived in the test). (d) Refusals, one line each. (e) The command line.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from functools import cache

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from boostnet import dcbus as busmod  # the physics: simulate_bus reads bus_voltage there
from boostnet.bus import MAX_COUPLING, BusScenario, load_bus, parse_bus, simulate_bus
from boostnet.controllers import MPC, FixedDuty
from boostnet.errors import ConfigError

from .stagehelp import ROOT

FS = 20_000.0
T = 1.0 / FS
RTOL = ATOL = 1e-12
NU = 10 * RTOL
PAPER = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=FS, vin_v=70.0)  # conf/plant/paper.yaml
DUTY = (0.30, 0.31)
DUR = 0.04
VIN = 70.0


def _raw(name, c_scales, **load):
    return dict(
        name=name,
        duration_s=DUR,
        vref_v=[[0.0, 95.0]],
        vin_v=[[0.0, VIN]],
        initial={"vc_v": 90.0, "il_a": 5.0},
        converters=[
            dict(cable_ohm=0.05, c_scale=c_scales[0]),
            dict(cable_ohm=0.08, l_scale=1.5, c_scale=c_scales[1], rl_scale=1.2),
        ],
        **load,
    )


OPEN_LOOP = [
    _raw("r_10mF", (0.1, 0.15), load_ohm=[[0.0, 10.0], [0.02, 7.0]]),
    _raw(
        "zip_10mF",
        (0.1, 0.15),
        load_ohm=[[0.0, 12.0]],
        load_a=[[0.0, 1.0]],
        load_w=[[0.0, 300.0], [0.02, 500.0]],
        load_cutout_v=50.0,
    ),
    _raw(
        "cpl_paper",
        (1.0, 0.8),
        load_ohm=[[0.0, 12.0]],
        load_w=[[0.0, 300.0], [0.02, 500.0]],
        load_cutout_v=50.0,
    ),
]


# --------------------------------------------------------------------------------------- oracle
class Plant:
    """The buses' parameters as arrays (B, 2) and their load per period, read from the raw dicts."""

    def __init__(self, raws):
        buses = [parse_bus(r) for r in raws]
        conv = [r["converters"] for r in raws]
        self.l = np.array([[PAPER["l_h"] * c.get("l_scale", 1.0) for c in cs] for cs in conv])
        self.c = np.array([[PAPER["c_f"] * c.get("c_scale", 1.0) for c in cs] for cs in conv])
        self.rl = np.array([[PAPER["rl_ohm"] * c.get("rl_scale", 1.0) for c in cs] for cs in conv])
        self.r = np.array([[c["cable_ohm"] for c in cs] for cs in conv])
        self.buses = buses
        self.raws = raws

    def load(self, k):
        """(1/R, I, P) per bus in period k (events at the nearest boundary)."""

        def at(key, default):
            out = []
            for raw in self.raws:
                val = default
                for t, v in raw.get(key, [[0.0, default]]):
                    if round(t / T) <= k:
                        val = v
                out.append(val)
            return np.array(out, dtype=float)

        return 1.0 / at("load_ohm", np.inf), at("load_a", 0.0), at("load_w", 0.0)

    def vbus(self, v, gr, ia, pw):
        """The bus node: sum_k (v_k - v_b)/r_k = gr v_b + I + P/v_b, the higher root. v: (..., B, 2)."""
        r = self.r
        a = 1.0 / r[:, 0] + 1.0 / r[:, 1] + gr
        c = v[..., 0] / r[:, 0] + v[..., 1] / r[:, 1] - ia
        return (c + np.sqrt(c * c - 4.0 * a * pw)) / (2.0 * a)

    def rhs(self, u, gr, ia, pw, shape, model=None):
        """d/dt of states (..., B, 2, m): [i, v] (+ [q, y, z, s, ys] against ``model`` =
        (g, j, c, vo0): the neglected current eps = io - (g v + j), and its coupling part alone,
        c (v_o - v_o0), from the other converter's start voltage vo0)."""

        def f(t, y):
            y = y.reshape(shape)
            i, v = y[..., 0], y[..., 1]
            vb = self.vbus(v, gr, ia, pw)
            io = (v - vb[..., None]) / self.r
            out = [(VIN - self.rl * i - (1.0 - u) * v) / self.l, ((1.0 - u) * i - io) / self.c]
            if model is not None:
                g, j, c, vo0 = model
                eps = io - (g * v + j)
                coupling = c * (v[..., ::-1] - vo0)
                out += [eps / self.c, (1.0 - u) * y[..., 2] / self.l, eps * eps / self.c]
                out += [coupling / self.c, (1.0 - u) * y[..., 5] / self.l]
            return np.stack(out, -1).ravel()

        return f

    def period(self, y, k, model=None):
        """One PWM period of states ``y`` (..., B, 2, m) from t = k T, sub-interval by sub-interval."""
        gr, ia, pw = self.load(k)
        marks = [0.0, DUTY[0] * T, DUTY[1] * T, T]
        for a, b in zip(marks, marks[1:]):
            u = np.array([1.0 if a < d * T else 0.0 for d in DUTY])
            sol = solve_ivp(
                self.rhs(u, gr, ia, pw, y.shape, model),
                (a, b),
                y.ravel(),
                method="DOP853",
                rtol=RTOL,
                atol=ATOL,
            )
            assert sol.success
            y = sol.y[:, -1].reshape(y.shape)
            assert np.all(y[..., 0] > 0.0), "left CCM: the oracle's diodes are assumed conducting"
        return y

    def w(self, e):
        """The energy norm of state differences (..., B, 2, 2) -> (..., B)."""
        return np.sqrt((self.l * e[..., 0] ** 2 + self.c * e[..., 1] ** 2).sum(-1))


@cache
def _open_loop():
    plant = Plant(OPEN_LOOP)
    res = simulate_bus(plant.buses, [FixedDuty(DUTY[0]), FixedDuty(DUTY[1])], PAPER, on_diverge="raise")
    n = int(round(DUR * FS))
    y = np.stack([np.full((len(OPEN_LOOP), 2), 5.0), np.full((len(OPEN_LOOP), 2), 90.0)], -1)
    traj = [y]
    for k in range(n):
        y = plant.period(y, k)
        traj.append(y)
    return plant, res, np.array(traj)  # (n+1, B, 2, 2)


def _sim_states(res):
    return np.stack([res.il_a.transpose(0, 2, 1), res.vc_v.transpose(0, 2, 1)], -1)  # (n+1, B, 2, 2)


def _local(plant, res):
    """Every period of the run from the simulator's state, at once: (delta, pred, b, nu, eta, model)."""
    x = _sim_states(res)
    n = x.shape[0] - 1
    loads = np.array([plant.load(k) for k in range(n)])  # (n, 3, B)
    gr, ia, pw = loads[:, 0], loads[:, 1], loads[:, 2]
    v0 = x[:-1, ..., 1]
    vb0 = plant.vbus(v0, gr, ia, pw)
    r = plant.r
    d = 1.0 / r[:, 0] + 1.0 / r[:, 1] + gr - pw / vb0**2  # the node's incremental conductance
    g = (1.0 - 1.0 / (r * d[..., None])) / r  # the docstring's model of each period
    j = (v0 - vb0[..., None]) / r - g * v0
    c = -1.0 / (r * r[:, ::-1] * d[..., None])  # d io_k / d v_o: the bus node's equation differentiated
    # Every period's load is constant: one vectorised solve per sub-interval for all of them.
    y = np.concatenate([x[:-1], np.zeros(x[:-1].shape[:-1] + (5,))], -1)
    marks = [0.0, DUTY[0] * T, DUTY[1] * T, T]
    for a, b in zip(marks, marks[1:]):
        u = np.array([1.0 if a < dd * T else 0.0 for dd in DUTY])
        f = plant.rhs(u, gr, ia, pw, y.shape, (g, j, c, v0[..., ::-1]))
        sol = solve_ivp(f, (a, b), y.ravel(), method="DOP853", rtol=RTOL, atol=ATOL)
        assert sol.success
        y = sol.y[:, -1].reshape(y.shape)
    delta = x[1:] - y[..., :2]
    pred = np.stack([-y[..., 3], y[..., 2]], -1)
    coupling = np.stack([-y[..., 6], y[..., 5]], -1)
    b = np.sqrt(T * y[..., 4].sum(-1))
    nu = NU * plant.w(x[:-1])
    rate = (
        1.0 / np.sqrt(plant.l * plant.c)
        + plant.rl / plant.l
        + np.abs(g) / plant.c
        + 1.0 / (r * r[:, ::-1] * d[..., None] * plant.c)
    ).max(axis=(0, 2))
    return delta, pred, coupling, b, nu, T * rate, (g, j, d, gr, pw, vb0)


def test_open_loop_matches_solve_ivp_of_the_coupled_plant_within_the_splitting_bounds():
    plant, res, traj = _open_loop()
    x = _sim_states(res)
    delta, pred, coupling, b, nu, eta, (g, _, d, gr, pw, vb0) = _local(plant, res)
    # The bounds' premises: dissipative models, an incrementally passive true load on both runs.
    assert np.all(g >= 0)
    assert np.all(gr - pw / vb0**2 >= 0)
    vb_true = np.array([plant.vbus(traj[k, ..., 1], *plant.load(k)) for k in range(len(traj) - 1)])
    assert np.all(gr - pw / vb_true**2 >= 0)
    # The oracle's bus node is the simulator's.
    np.testing.assert_allclose(res.vbus_v[:-1], vb0, rtol=1e-13, atol=0)
    # Local: the rigorous bound, and the first-order formula of the docstring.
    wd = plant.w(delta)
    assert np.all(wd <= b + nu), (wd / b).max(axis=0)
    resid = plant.w(delta - pred)
    assert np.all(resid <= eta * b + nu), (resid / b).max(axis=0)
    # ... which is the other converter's voltage change held back, nothing else (independent of the
    # model's g and j: a linearisation both got wrong would show here).
    cres = plant.w(delta - coupling)
    assert np.all(cres <= eta * b + nu), (cres / b).max(axis=0)
    # Global: the local bounds summed (incremental passivity of the true plant).
    e = x - traj
    we = plant.w(e)
    bound = np.concatenate([np.zeros((1, len(OPEN_LOOP))), np.cumsum(b + nu, axis=0)])
    assert np.all(we <= bound), (we[1:] / bound[1:]).max(axis=0)
    ev = np.abs(e[..., 1]).max(axis=0)  # (B, 2), volts
    assert np.all(ev <= bound[-1][:, None] / np.sqrt(plant.c))
    evb = np.abs(res.vbus_v[:-1] - vb_true).max(axis=0)
    assert np.all(evb <= ev.max(axis=1))  # d v_b / d v_k sums to G/D <= 1
    for q, raw in enumerate(OPEN_LOOP):
        print(
            f"{raw['name']}: max |e_v| {ev[q].max():.3g} V, bus {evb[q]:.3g} V, max |e_i| "
            f"{np.abs(e[:, q, :, 0]).max():.3g} A; W(e)/B max {(we[1:, q] / bound[1:, q]).max():.3f}, "
            f"final bound {bound[-1, q] / np.sqrt(plant.c[q].min()):.3g} V; local W(delta)/b max "
            f"{(wd[:, q] / b[:, q]).max():.3f}, first-order residual/b max {(resid[:, q] / b[:, q]).max():.4f}, "
            f"coupling-only {(cres[:, q] / b[:, q]).max():.4f} (eta {eta[q]:.3f})"
        )


def test_a_mutant_that_holds_the_bus_voltage_fails_the_local_checks(monkeypatch):
    """The converter sees only its cable (g = 1/r): the first-order formula no longer holds."""
    plant, _, _ = _open_loop()
    real = busmod.bus_voltage

    def held(*args):
        vb, d, disc = real(*args)
        return vb, np.full_like(d, np.inf), disc

    monkeypatch.setattr(busmod, "bus_voltage", held)
    res = simulate_bus(plant.buses, [FixedDuty(DUTY[0]), FixedDuty(DUTY[1])], PAPER)
    delta, pred, coupling, b, nu, eta, _ = _local(plant, res)
    assert np.any(plant.w(delta) > b + nu)
    assert np.any(plant.w(delta - pred) > eta * b + nu)
    assert np.any(plant.w(delta - coupling) > eta * b + nu)


def test_the_coupling_limit_is_refused():
    raw = _raw("stiff", (0.1, 0.15), load_ohm=[[0.0, 10.0]])
    raw["converters"][0]["cable_ohm"] = raw["converters"][1]["cable_ohm"] = 0.03  # kappa 0.083
    with pytest.raises(ConfigError, match="cable_ohm") as err:
        simulate_bus([parse_bus(raw)], FixedDuty(0.3), PAPER)
    assert str(MAX_COUPLING) in str(err.value) and "\n" not in str(err.value)


# ------------------------------------------------------------------------------- (b) symmetry
SYM = dict(
    name="sym",
    duration_s=0.15,
    vref_v=[[0.0, 95.0]],
    vin_v=[[0.0, 70.0]],
    load_ohm=[[0.0, 20.0], [0.1, 10.0]],
    load_w=[[0.0, 0.0], [0.05, 300.0]],
    load_cutout_v=50.0,
    initial={"vc_v": 70.0, "il_a": 0.0},
    converters=[dict(cable_ohm=0.07, droop_ohm=0.25, l_scale=1.2, c_scale=0.9, rl_scale=1.1)] * 2,
)


@pytest.mark.parametrize("distinct", [False, True], ids=["one MPC for both", "an MPC each"])
def test_identical_converters_give_bit_identical_rows(distinct):
    ctrl = [MPC(), MPC()] if distinct else MPC()
    res = simulate_bus([parse_bus(SYM)], ctrl, PAPER)
    for arr in (res.vc_v, res.il_a, res.io_a, res.vref_v, res.s):
        assert np.array_equal(arr[:, 0], arr[:, 1], equal_nan=True)
    assert np.all(np.isfinite(res.vc_v)) and res.s[:, 0].std() > 0
    m = res.metrics().set_index(["segment", "metric"])["value"]
    for g in range(3):
        assert m[(g, "share1_pct")] == 50.0 and m[(g, "ideal_share1_pct")] == 50.0


# ------------------------------------------------------------------------------- (c) droop share
def test_two_mpcs_with_droop_share_as_droop_predicts_up_to_the_mpcs_own_output_resistance():
    """The MPC tracks i_ref = K (vref_k - v_k) + b, so in steady state its mean inductor current
    i_L,k = b + K (vref_k - v_k): v_k = vref_k + (b - i_L,k)/K. A boost converter's input current is
    its output power over Vin, i_L,k ~ (V/Vin) io_k (losses aside), so each MPC adds its own output
    resistance delta = V / (Vin K) (0.136 ohm at 95 V from 70 V, K = 10 A/V) beside its droop, and
    a common offset b/K that shifts both alike. The measured share is checked against droop with
    delta (within 0.3 pp: the losses in rL, the ripple, the bus sitting a little below Vref) and
    against the droop-ideal share within |ideal - predicted| + 0.3 pp: the MPC's own steady-state
    error, different for the two converters because their currents differ, moves the share
    towards equal currents (here by 3.4 pp)."""
    shipped = yaml.safe_load((ROOT / "conf" / "bus" / "bus_share.yaml").read_text())
    raw = dict(shipped, name="share_short", duration_s=0.3, load_ohm=[[0.0, 20.0], [0.2, 10.0]])
    bus = parse_bus(raw)
    mpc = MPC()
    res = simulate_bus([bus], mpc, PAPER)
    # A bus batched with another runs as it does alone (rows in lock-step, nothing shared).
    other = simulate_bus([parse_bus(SYM), bus], mpc, PAPER)
    for key in ("vc_v", "il_a", "io_a", "s"):
        np.testing.assert_array_equal(getattr(other, key)[:, :, 1], getattr(res, key)[:, :, 0])
    # The references are drooped by the measured output currents.
    droop = np.array([c["droop_ohm"] for c in raw["converters"]])
    np.testing.assert_array_equal(res.vref_v[:, :, 0], res.vref_bus_v[:, :1] - droop * res.io_a[:, :, 0])
    m = res.metrics().set_index(["segment", "metric"])["value"]
    (r1, d1), (r2, d2) = ((c["cable_ohm"], c.get("droop_ohm", 0.0)) for c in raw["converters"])
    ideal = 100 * (r2 + d2) / (r1 + d1 + r2 + d2)
    delta = 95.0 / (70.0 * mpc.k_a_per_v)
    predicted = 100 * (r2 + d2 + delta) / (r1 + d1 + r2 + d2 + 2 * delta)
    for g in (0, 1):
        share = m[(g, "share1_pct")]
        assert m[(g, "ideal_share1_pct")] == pytest.approx(ideal, abs=1e-12)
        assert abs(share - predicted) <= 0.3, (g, share, predicted)
        assert abs(share - ideal) <= abs(ideal - predicted) + 0.3
        assert abs(m[(g, "vbus_sse_v")]) <= 0.02 * 95.0  # inside the 2 % band
        assert m[(g, "share_err_pp")] == pytest.approx(share - ideal)


def test_networks_come_from_the_data_folder_and_one_blind_to_vref_ignores_droop(tmp_path):
    """``mpc ann_br`` builds the network as trial.py does (through lineage from <data>/train/br).
    The paper's network has no weight on vref_v (Vref = 95 V throughout its training data, and
    MATLAB-style processing drops a constant input): droop then moves its reference and nothing
    else, which the command notes."""
    from boostnet.bus import _ignores_vref, run
    from boostnet.controllers.ann import ANNController

    from .report_fixture import write_fixtures

    data = tmp_path / "data"
    write_fixtures(data)
    raw = dict(SYM, name="ann_short", duration_s=0.02, load_ohm=[[0.0, 20.0]], load_w=[[0.0, 0.0]])
    raw["converters"] = [dict(c) for c in SYM["converters"]]  # no YAML aliases
    path = tmp_path / "ann_short.yaml"
    path.write_text(yaml.safe_dump(raw))
    res, _, notes = run(str(path), ["mpc", "ann_br"], data_dir=data)
    assert res.controllers == ("mpc", "ann_br") and np.all(np.isfinite(res.vc_v))
    assert notes == []  # the fixture's network does weigh vref_v
    net = ANNController({**_fixture_arrays(data)}, ["vref_v", "vc_v", "il_a"], name="ann_br")
    assert not _ignores_vref(net)
    net.arrays["W1"] = net.arrays["W1"].copy()
    net.arrays["W1"][:, 0] = 0.0  # as the paper's network
    assert _ignores_vref(net)
    runs = []
    for droop in (0.25, 0.0):
        raw["converters"] = [dict(cable_ohm=0.05, droop_ohm=0.2), dict(cable_ohm=0.1, droop_ohm=droop)]
        runs.append(simulate_bus([parse_bus(raw)], [MPC(), net], PAPER))
    a, b = runs
    assert not np.array_equal(a.vref_v[:, 1], b.vref_v[:, 1])  # the droop acts on its reference ...
    for x, y in ((a.vc_v, b.vc_v), (a.s, b.s), (a.io_a, b.io_a)):
        np.testing.assert_array_equal(x, y)  # ... and on nothing else


def _fixture_arrays(data):
    from boostnet.network import load_network

    return load_network(data / "train" / "br")[0]


# ------------------------------------------------------------------------------- (d) refusals
GOOD = dict(
    name="good",
    duration_s=0.01,
    vref_v=[[0.0, 95.0]],
    load_ohm=[[0.0, 20.0]],
    converters=[dict(cable_ohm=0.05, droop_ohm=0.2), dict(cable_ohm=0.1)],
)


def _with(**change):
    raw = yaml.safe_load(yaml.safe_dump(GOOD))
    for key, val in change.items():
        if key.startswith("c0_"):
            raw["converters"][0][key[3:]] = val
        elif val is None:
            raw.pop(key)
        else:
            raw[key] = val
    return raw


BAD = [
    (_with(converters=[dict(cable_ohm=0.05)]), "converters", "exactly 2"),
    (_with(converters=[dict(cable_ohm=0.05)] * 3), "converters", "exactly 2"),
    (_with(converters=None), "converters", "exactly 2"),
    (_with(converters={"cable_ohm": 0.05}), "converters", "exactly 2"),
    (_with(converters=[0.05, dict(cable_ohm=0.1)]), "converters[0]", "a mapping"),
    (_with(c0_cable_ohm=0), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),
    (_with(c0_cable_ohm=-0.05), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),
    (_with(c0_cable_ohm=float("inf")), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),
    (_with(c0_cable_ohm=float("nan")), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),
    (_with(c0_cable_ohm=True), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),
    (_with(c0_cable_ohm=10**400), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),
    (_with(converters=[dict(droop_ohm=0.2), dict(cable_ohm=0.1)]), "converters[0].cable_ohm", "(missing)"),
    (_with(c0_cable_ohm=1e-300), "converters[0].cable_ohm", "[0.0001, 1000] ohm"),  # once NaN, with warnings
    (_with(c0_droop_ohm=-0.1), "converters[0].droop_ohm", "[0, 100] ohm"),
    (_with(c0_droop_ohm=1e300), "converters[0].droop_ohm", "[0, 100] ohm"),
    (_with(c0_l_scale=0), "converters[0].l_scale", "> 0"),
    (_with(c0_c_scale="1"), "converters[0].c_scale", "> 0"),
    (_with(c0_cable=0.05), "converters[0].cable", "one of the keys"),
    (_with(plant={"l_scale": 1.1}), "bus good", "one of the keys"),
    (_with(colour="blue"), "bus good", "one of the keys"),
    (_with(name="bad name!"), "bus: name", "letters"),
    (_with(vin_v=[[0.0, 100.0]]), "vref_v", "cannot step down"),  # the scenario's own rule
    (_with(load_w=[[0.0, 500.0]]), "load_cutout_v", "cut-out"),
    ([1, 2], "scenario", "mapping"),
]


@pytest.mark.parametrize("raw, key, says", BAD, ids=[f"{b[1]}-{i}" for i, b in enumerate(BAD)])
def test_bad_bus_files_are_refused_in_one_line(raw, key, says):
    with pytest.raises(ConfigError) as err:
        parse_bus(raw)
    msg = str(err.value)
    assert key in msg and says in msg and "\n" not in msg, msg


def test_a_good_file_round_trips_and_defaults():
    bus = parse_bus(GOOD)
    assert isinstance(bus, BusScenario) and bus.converters[1].droop_ohm == 0.0
    assert bus.converters[1].l_scale == bus.converters[1].c_scale == bus.converters[1].rl_scale == 1.0
    assert parse_bus(bus.to_dict()) == bus
    assert bus.ideal_share() == pytest.approx(0.1 / 0.35)
    for name in ("bus_share", "bus_cpl"):
        shipped = load_bus(name)
        assert shipped.name == name and len(shipped.converters) == 2


# ------------------------------------------------------------------------------- (e) command line
ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONDONTWRITEBYTECODE="1")


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "boostnet.bus", *args],
        cwd=ROOT,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_the_command_prints_the_share_table_and_writes_the_figure(tmp_path):
    out = tmp_path / "fig" / "bus.png"
    r = _cli("bus_share", "mpc", "mpc", "--out", str(out), "--data-dir", str(tmp_path / "none"))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    head = next(i for i, s in enumerate(lines) if s.startswith("scenario"))
    assert "share1 (%)" in lines[head] and "ideal (%)" in lines[head]
    rows = [s.split() for s in lines[head + 2 : head + 4]]
    assert [row[:2] for row in rows] == [["bus_share", "0"], ["bus_share", "1"]]
    assert all(abs(float(row[10])) < 5.0 for row in rows)  # share error (pp)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args, says",
    [
        (["BAD"], "cable_ohm"),
        (["bus_share", "mpc"], "2 controller names"),
        (["bus_share", "mpc", "nope"], "controller"),
        (["bus_share", "mpc", "ann_br"], "train"),  # no network in the data folder
        (["no_such_bus"], "bus_share"),
    ],
)
def test_the_command_refuses_bad_input_in_one_line_with_exit_2(tmp_path, args, says):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_with(c0_cable_ohm=0)))
    args = [str(bad) if a == "BAD" else a for a in args]
    r = _cli(*args, "--data-dir", str(tmp_path / "empty"))
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and says in err[0], r.stderr
    assert "Traceback" not in r.stderr


def test_a_bus_file_of_400_nested_brackets_is_one_line(tmp_path, capsys):
    p = tmp_path / "deep.yaml"
    p.write_text("[" * 400 + "]" * 400 + "\n")
    rc = importlib.import_module("boostnet.bus").main([str(p)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and "nested at most" in err[0], err
