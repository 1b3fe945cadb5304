"""The MPC's decisions, state by state, against an independent scalar MPC (issue #21).

The oracle is written from the documented rule only (controllers/mpc.py docstring, docs/paper-notes.md
sections 2-3): plain Python recursion over all 2^N switch sequences, the one-period maps of each
switch state from scipy's matrix exponential of the augmented system [[A, b], [0, 0]] (OFF) and the
closed-form exponentials of the decoupled ON mode, and the diode as the plant model says
(docs/paper-notes.md section 2): a period whose OFF current would end negative ends in DCM. The zero of
the current is found by scipy's brentq on the OFF solution written with numpy's eigen-decomposition
of A; the capacitor then only discharges into the load. Costs:

* current_reference: sum_j (i_ref(v(k+j-1)) - i(k+j))^2, i_ref = clip(K (Vref - v) + b, 0, I_max),
  b = i_bias or the load feed-forward v^2 g / Vin, v(k+j-1) the *predicted* voltage;
* paper_literal: sum_j (Vref - v(k+j))^2.

The decision is the first move of a cheapest sequence; ties go to OFF. Nothing of the MPC's
vectorised code or of boostnet.plant's closed-form maps is used by the oracle. Both plants of
conf/plant: C = 100 mF (``paper``) and C = 100 uF (``paper_100uF``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from boostnet.controllers import MPC
from boostnet.controllers.base import ControlContext
from boostnet.plant import ModeMaps, PlantParams

T = 50e-6
L_H, RL = 10e-3, 0.08
PLANTS = {"paper": 0.1, "paper_100uF": 100e-6}  # C of conf/plant/paper.yaml, paper_100uF.yaml


class ScalarModel:
    """Exact one-period maps of one scenario (L, C, rL, g), scalar floats."""

    def __init__(self, c_f, g):
        a_on = math.exp(-RL * T / L_H)
        self.on_ii, self.on_b = a_on, (1.0 - a_on) / RL  # i' = a i + (1 - a)/rL vin
        self.av = math.exp(-g * T / c_f)  # v' = exp(-g T / C) v
        aug = np.array(
            [
                [-RL / L_H, -1.0 / L_H, 1.0 / L_H],  # state (i, v, vin), vin constant
                [1.0 / c_f, -g / c_f, 0.0],
                [0.0, 0.0, 0.0],
            ]
        )
        self.off = [[float(x) for x in row] for row in expm(aug * T)[:2]]
        self.g, self.c_f = g, c_f
        lam, vec = np.linalg.eig(aug[:2, :2])  # OFF mode: x(t) = x_eq + V exp(lam t) V^-1 (x0 - x_eq)
        self.lam, self.vec, self.vec_inv = lam, vec, np.linalg.inv(vec)

    def off_at(self, t, i, v, vin):
        """The conducting OFF solution at time t (eigen-decomposition; independent of expm)."""
        ve = vin / (1.0 + RL * self.g)
        xe = np.array([self.g * ve, ve])
        x = xe + (self.vec @ (np.exp(self.lam * t) * (self.vec_inv @ (np.array([i, v]) - xe)))).real
        return float(x[0]), float(x[1])

    def step(self, u, i, v, vin):
        if u:
            return self.on_ii * i + self.on_b * vin, self.av * v
        if i <= 0.0 and v >= vin:  # the diode is blocked: the capacitor discharges into the load
            return 0.0, self.av * v
        (a, b, c), (d, e, f) = self.off
        i2 = a * i + b * v + c * vin
        if i2 < 0.0:  # the current reaches zero inside the period: DCM from then on
            t0 = brentq(lambda t: self.off_at(t, i, v, vin)[0], 0.0, T, xtol=1e-16, rtol=1e-14)
            v0 = self.off_at(t0, i, v, vin)[1]
            return 0.0, v0 * math.exp(-self.g * (T - t0) / self.c_f)
        return i2, d * i + e * v + f * vin


_MODELS: dict = {}


def scalar_model(c_f, g) -> ScalarModel:
    key = (float(c_f), float(g))
    if key not in _MODELS:
        _MODELS[key] = ScalarModel(*key)
    return _MODELS[key]


def oracle_costs(model, v, i, vref, vin, g, n, cost, k=10.0, bias=6.5, i_max=40.0, ff=False):
    """(cheapest cost of the sequences starting OFF, ... starting ON), by plain recursion."""
    best = [math.inf, math.inf]

    def rec(depth, i, v, acc, first):
        if depth == n:
            best[first] = min(best[first], acc)
            return
        b = v * v * g / vin if ff else bias
        i_ref = min(max(k * (vref - v) + b, 0.0), i_max)
        for u in (0, 1):
            i2, v2 = model.step(u, i, v, vin)
            c = (i_ref - i2) ** 2 if cost == "current_reference" else (vref - v2) ** 2
            rec(depth + 1, i2, v2, acc + c, u if depth == 0 else first)

    rec(0, i, v, 0.0, 0)
    return best


def context(c_f, g, vin):
    b = g.size
    p = PlantParams.broadcast(b, L_H, c_f, RL)
    return ControlContext(t_s=T, model=p, maps=ModeMaps.build(p, g, T), g_s=g, vin_v=vin)


G_LEVELS = np.concatenate(
    [[0.0], 1.0 / np.geomspace(5.0, 1000.0, 23)]
)  # load conductances (S): open .. 5 ohm


def random_states(b, seed):
    rng = np.random.default_rng(seed)
    v = rng.uniform(60.0, 115.0, b)
    i = rng.uniform(0.0, 40.0, b)
    i[rng.uniform(size=b) < 0.15] = 0.0  # some states with the diode blocked
    g = rng.choice(G_LEVELS, b)
    vin = rng.uniform(60.0, 80.0, b)
    vref = rng.uniform(85.0, 105.0, b)
    return v, i, vref, vin, g


CASES = [
    (n, cost, ff)
    for n in (1, 2, 3, 4)
    for cost, ff in (("current_reference", False), ("current_reference", True), ("paper_literal", False))
]


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize("n,cost,ff", CASES, ids=[f"N{n}-{c}{'-ff' if f else ''}" for n, c, f in CASES])
def test_decisions_equal_the_scalar_enumeration(plant, n, cost, ff):
    c_f = PLANTS[plant]
    b = 2000
    v, i, vref, vin, g = random_states(b, seed=10 * n + len(cost) + ff)
    got = MPC(horizon=n, cost=cost, load_feedforward=ff).decide(v, i, vref, context(c_f, g, vin))
    assert got.shape == (b,) and set(np.unique(got)) <= {0.0, 1.0}
    want, ambiguous = np.empty(b), 0
    for k in range(b):
        off, on = oracle_costs(scalar_model(c_f, g[k]), v[k], i[k], vref[k], vin[k], g[k], n, cost, ff=ff)
        want[k] = 1.0 if on < off else 0.0
        if abs(on - off) <= 1e-9 * (1.0 + abs(on) + abs(off)) and on != off:
            ambiguous += 1  # within rounding of the two implementations
            want[k] = got[k]
    assert ambiguous <= b // 100
    bad = np.flatnonzero(got != want)
    assert bad.size == 0, [(v[k], i[k], vref[k], vin[k], g[k], got[k]) for k in bad[:5]]
    # the states exercise both decisions (a constant answer would not be a test)
    assert 0.05 < want.mean() < 0.95


def tie_states(c_f, b, seed, above_vref):
    """Diode blocked (i = 0, v > Vin): OFF and ON give the same v(k+1), so the literal cost ties."""
    rng = np.random.default_rng(seed)
    vin = rng.uniform(60.0, 80.0, b)
    vref = np.full(b, 95.0)
    v = rng.uniform(96.0, 110.0, b) if above_vref else vin + rng.uniform(1.0, 30.0, b)
    g = rng.choice(G_LEVELS if c_f > 1e-2 else G_LEVELS[G_LEVELS <= 0.01], b)
    return v, np.zeros(b), vref, vin, g


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_ties_go_to_off(plant, n):
    """On states where the cheapest OFF-first and ON-first sequences cost exactly the same, the
    documented rule (ties go to switch OFF) decides, in the fast path (N = 1) and the enumeration."""
    c_f = PLANTS[plant]
    b = 200
    v, i, vref, vin, g = tie_states(c_f, b, seed=n, above_vref=n > 1)
    tie = np.zeros(b, bool)
    for k in range(b):
        off, on = oracle_costs(scalar_model(c_f, g[k]), v[k], i[k], vref[k], vin[k], g[k], n, "paper_literal")
        tie[k] = off == on
    assert tie.sum() >= b // 2, tie.sum()  # real, exact ties (all-OFF and all-ON discharge alike)
    got = MPC(horizon=n, cost="paper_literal").decide(v, i, vref, context(c_f, g, vin))
    assert np.all(got[tie] == 0.0)


def test_open_circuit_tie_every_horizon():
    """g = 0 and the diode blocked: v stays exactly where it is whatever the switch does while the
    current is zero, so all-OFF and all-ON tie exactly for every N; the answer is OFF."""
    v, vin = np.array([100.0, 96.0, 120.0]), np.full(3, 70.0)
    for n in range(1, 6):
        for c_f in PLANTS.values():
            for vk in v:
                off, on = oracle_costs(ScalarModel(c_f, 0.0), vk, 0.0, 95.0, 70.0, 0.0, n, "paper_literal")
                assert off == on == n * (vk - 95.0) ** 2
            got = MPC(horizon=n, cost="paper_literal").decide(
                v, np.zeros(3), np.full(3, 95.0), context(c_f, np.zeros(3), vin)
            )
            assert np.array_equal(got, np.zeros(3))
