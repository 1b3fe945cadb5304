"""The long-horizon voltage MPC (expert=mpc_long): its decisions against the enumeration MPC,
its block maps against the plant, its hard current limit, and its config checks."""

from __future__ import annotations

import numpy as np
import pytest

from boostnet.controllers import MPC, LongHorizonMPC, make_expert
from boostnet.controllers.base import ControlContext
from boostnet.controllers.mpc_long import expand_blocks
from boostnet.errors import ConfigError
from boostnet.plant import ModeMaps, PlantParams, step_switch

T = 50e-6
PLANTS = {"paper": 0.1, "paper_100uF": 1e-4}


def context(c_f, g, vin):
    p = PlantParams.broadcast(g.size, 0.01, c_f, 0.08)
    return ControlContext(t_s=T, model=p, maps=ModeMaps.build(p, g, T), g_s=g, vin_v=vin)


def random_states(b, seed):
    rng = np.random.default_rng(seed)
    g = 1.0 / rng.choice([np.inf, 200.0, 20.0, 10.0, 6.0], b)
    vin = rng.uniform(60.0, 80.0, b)
    i = np.where(rng.random(b) < 0.2, 0.0, rng.uniform(0.0, 45.0, b))
    v = rng.uniform(60.0, 130.0, b)
    vref = rng.uniform(80.0, 120.0, b)
    return v, i, vref, vin, g


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_without_blocking_it_is_the_enumeration_mpc_decision_for_decision(plant, n):
    """blocking [1], no current limit: (w_v, w_i) = (1, 0) is cost paper_literal, (0, 1) is
    current_reference, on 10 000 random states (both decisions well represented)."""
    v, i, vref, vin, g = random_states(10_000, seed=n)
    ctx = context(PLANTS[plant], g, vin)
    for cost, w_v, w_i, ff in (
        ("paper_literal", 1.0, 0.0, False),
        ("current_reference", 0.0, 1.0, False),
        ("current_reference", 0.0, 1.0, True),
    ):
        want = MPC(horizon=n, cost=cost, load_feedforward=ff).decide(v, i, vref, ctx)
        long = LongHorizonMPC(horizon=n, blocking=[1], w_v=w_v, w_i=w_i, load_feedforward=ff, i_limit_a=None)
        long.reset(ctx)
        got = long.decide(v, i, vref, ctx)
        assert 0.05 < want.mean() < 0.95
        assert np.array_equal(got, want), (cost, np.flatnonzero(got != want)[:5])


def brute_force(ctrl, v, i, vref, ctx):
    """Every sequence rolled out with the plant's own one-period steps (step_switch), one block
    period at a time: the costs the MPC's closed-form block maps must reproduce."""
    b = v.size
    blocks = ctrl.blocks
    best_cost = np.full(b, np.inf)
    best_excess = np.full(b, np.inf)
    best_first = np.zeros(b)
    feasible_found = np.zeros(b, bool)
    p, g, vin = ctx.model, ctx.g_s, ctx.vin_v
    for seq in range(2 ** len(blocks)):
        moves = [(seq >> j) & 1 for j in range(len(blocks))]
        ii, vv = i.copy(), v.copy()
        cost, excess, prev = np.zeros(b), np.full(b, -np.inf), None
        for u, m in zip(moves, blocks):
            v0 = vv
            for _ in range(m):
                ii, vv = step_switch(ii, vv, np.full(b, float(u)), vin, ctx.maps, p, g, T)
            i_ref = np.clip(ctrl.k_a_per_v * (vref - v0) + ctrl.i_bias_a, 0.0, ctrl.i_max_a)
            cost = cost + ctrl.w_v * (vref - vv) ** 2 + ctrl.w_i * (i_ref - ii) ** 2
            if prev is not None and u != prev:
                cost = cost + ctrl.w_sw
            prev = u
            excess = np.maximum(excess, ii - ctrl.i_limit_a)
        feasible = excess <= 0
        better = feasible & (~feasible_found | (cost < best_cost))
        best_cost = np.where(better, cost, best_cost)
        best_first = np.where(better, moves[0], best_first)
        feasible_found |= feasible
        fallback = ~feasible_found & (excess < best_excess)
        best_excess = np.where(~feasible_found & fallback, excess, best_excess)
        best_first = np.where(~feasible_found & fallback, moves[0], best_first)
    return best_first, best_cost


@pytest.mark.parametrize("plant", list(PLANTS))
def test_blocked_decisions_equal_brute_force_with_the_plants_own_steps(plant):
    """Move blocking with the exact m-period maps: the decision and the optimal cost equal a
    brute force that rolls every sequence out period by period with step_switch (DCM, current
    limit and switching term included). Blocks longer than the OFF map's reach (15 periods on
    100 uF) are split into pieces."""
    v, i, vref, vin, g = random_states(400, seed=3)
    ctx = context(PLANTS[plant], g, vin)
    ctrl = LongHorizonMPC(horizon=5, blocking=[1, 3, 18], w_v=1.0, w_i=0.05, w_sw=2.0, i_limit_a=40.0)
    ctrl.reset(ctx)
    got, cost, *_ = ctrl.enumerate(v, i, vref, ctx)
    want, want_cost = brute_force(ctrl, v, i, vref, ctx)
    ok = np.isfinite(want_cost)
    assert ok.mean() > 0.8 and (~ok).any()  # feasible states, and some where the limit binds everywhere
    np.testing.assert_allclose(cost[ok], want_cost[ok], rtol=1e-9)
    # A state whose two best sequences differ by less than rounding may go either way.
    assert np.mean(got == want) > 0.995
    assert 0.05 < got.mean() < 0.95


def test_block_pattern_and_span():
    assert expand_blocks(5, [1, 20]) == [1, 20, 20, 20, 20]
    assert expand_blocks(3, [2, 3, 4]) == [2, 3, 4]
    c = LongHorizonMPC(horizon=10, blocking=[1, 20])
    assert c.span_s(T) == pytest.approx(181 * T)


def test_hard_current_limit_is_never_exceeded_when_a_feasible_sequence_exists():
    """Start-up states near the limit: the decision's next current stays <= i_limit_a."""
    rng = np.random.default_rng(7)
    b = 5000
    v = rng.uniform(70.0, 94.0, b)
    i = rng.uniform(30.0, 40.0, b)
    vin, g = np.full(b, 70.0), np.full(b, 1 / 20.0)
    ctx = context(0.1, g, vin)
    ctrl = LongHorizonMPC(horizon=6, blocking=[1, 10], w_v=1.0, w_i=1.0, i_limit_a=40.0)
    ctrl.reset(ctx)
    d = ctrl.decide(v, i, np.full(b, 95.0), ctx)
    i_next, _ = step_switch(i, v, d, vin, ctx.maps, ctx.model, g, T)
    assert np.all(i_next <= 40.0) and d.mean() > 0.2
    unlimited = LongHorizonMPC(horizon=6, blocking=[1, 10], w_v=1.0, w_i=1.0, i_limit_a=None)
    unlimited.reset(ctx)
    i_free, _ = step_switch(
        i, v, unlimited.decide(v, i, np.full(b, 95.0), ctx), vin, ctx.maps, ctx.model, g, T
    )
    assert np.any(i_free > 40.0)  # the limit is what holds it


@pytest.mark.parametrize(
    "kwargs,key",
    [
        ({"horizon": 15}, "horizon"),
        ({"horizon": 3, "blocking": [1, 2, 3, 4]}, "blocking"),
        ({"blocking": [0]}, "blocking"),
        ({"blocking": [1, True]}, "blocking"),
        ({"w_v": -1.0}, "w_v"),
        ({"w_v": 0.0, "w_i": 0.0}, "w_v"),
        ({"w_sw": float("nan")}, "w_sw"),
        ({"i_limit_a": 0.0}, "i_limit_a"),
        ({"search": "beam"}, "search"),
    ],
)
def test_bad_parameters_are_one_line_errors(kwargs, key):
    with pytest.raises(ConfigError) as e:
        LongHorizonMPC(**kwargs)
    assert e.value.key == key and "\n" not in str(e.value)


def test_make_expert_picks_the_long_mpc_by_its_cost():
    assert isinstance(make_expert({"cost": "voltage", "horizon": 4, "blocking": [1, 5]}), LongHorizonMPC)
    assert isinstance(make_expert({"cost": "paper_literal", "horizon": 4}), MPC)


def test_a_blocking_list_as_long_as_the_horizon_is_accepted():
    from boostnet.pipeline import settings

    from .stagehelp import make_cfg

    st = settings.load(make_cfg("expert=mpc_long", "expert.horizon=3", "expert.blocking=[1,5,25]"))
    assert list(st.expert.blocking) == [1, 5, 25]
    with pytest.raises(ConfigError, match="expert.blocking"):
        settings.load(make_cfg("expert=mpc_long", "expert.horizon=3", "expert.blocking=[1,5,25,25]"))


def test_the_long_expert_decides_after_a_load_step_as_a_fresh_controller_does():
    import numpy as np

    from boostnet.controllers import LongHorizonMPC

    v, i, vref, vin, g = random_states(300, seed=5)
    ctx = context(0.1, g.copy(), vin)
    kw = dict(horizon=4, blocking=[1, 5], w_v=1.0, w_i=0.05, w_sw=0.0, i_limit_a=40.0)
    ctrl = LongHorizonMPC(**kw)
    ctrl.reset(ctx)
    ctrl.decide(v, i, vref, ctx)  # its block maps built for the first load
    g2 = np.where(np.isfinite(1 / np.where(g > 0, g, np.nan)), g * 4.0, 1 / 5.0)  # every load steps
    ctx.g_s[:] = g2  # as the simulator does at a load step: g in place, the one-period maps updated
    ctx.maps.update(np.arange(g2.size), ctx.model, ctx.g_s, ctx.t_s)
    after = ctrl.decide(v, i, vref, ctx)
    fresh_ctx = context(0.1, g2.copy(), vin)
    fresh = LongHorizonMPC(**kw)
    fresh.reset(fresh_ctx)
    want = fresh.decide(v, i, vref, fresh_ctx)
    assert np.array_equal(after, want)
