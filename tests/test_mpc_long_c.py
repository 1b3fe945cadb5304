"""The C search of the long-horizon MPC against the numpy enumeration it must reproduce."""

import os
import subprocess
import sys

import numpy as np
import pytest

from boostnet.controllers.base import ControlContext
from boostnet.controllers.mpc_long import LongHorizonMPC
from boostnet.errors import ConfigError
from boostnet.pipeline.paths import ROOT, SCENARIO_DIR
from boostnet.plant import ModeMaps, PlantParams, max_block_periods
from boostnet.scenario import load_scenario
from boostnet.simulation import simulate

mpc_long_c = pytest.importorskip("boostnet.controllers.mpc_long_c")

T = 50e-6
N_STATES = 10_000
LOADS = np.array([np.inf, 200.0, 20.0, 10.0, 6.0, 2.0])
CONFIGS = {
    "voltage_1x20": dict(horizon=10, blocking=[1, 20], w_v=1.0),
    "weighted_1x20": dict(horizon=10, blocking=[1, 20], w_v=1.0, weight_by_length=True),
    "mixed_1x5": dict(
        horizon=8, blocking=[1, 5], w_v=1.0, w_i=0.05, w_sw=0.5, load_feedforward=True, weight_by_length=True
    ),
    "single_no_limit": dict(horizon=6, blocking=[1], i_limit_a=None),
    "long_blocks": dict(horizon=5, blocking=[1, 40], w_v=1.0, w_i=0.02),  # 40 > 15 on 100 uF: 3 pieces
}
PLANT_C = {"100mF": 0.1, "100uF": 1e-4}


@pytest.fixture(scope="module", autouse=True)
def compiled():
    try:
        mpc_long_c._library()
    except ConfigError as exc:
        pytest.skip(str(exc))


def random_states(c_f: float, n: int = N_STATES, seed: int = 0):
    """(vc, il, vref, ctx): one scenario column per state, each with its own vin and load."""
    rng = np.random.default_rng(seed)
    il = rng.uniform(0.0, 45.0, n)
    il[rng.random(n) < 0.2] = 0.0  # diode blocked or just blocking: the DCM paths
    vc = rng.uniform(60.0, 130.0, n)
    vref = rng.uniform(80.0, 120.0, n)
    vin = rng.uniform(60.0, 80.0, n)
    r = LOADS[rng.integers(0, LOADS.size, n)]
    g = np.where(np.isinf(r), 0.0, 1.0 / r)
    p = PlantParams.broadcast(n, 0.01, c_f, 0.08)
    ctx = ControlContext(t_s=T, model=p, maps=ModeMaps.build(p, g, T), g_s=g, vin_v=vin)
    return vc, il, vref, ctx


def numpy_enumerate(ctrl, vc, il, vref, ctx, chunk: int = 2500):
    """LongHorizonMPC.enumerate's chosen sequence index, in chunks of states (bounded memory)."""
    out = []
    for s in range(0, vc.size, chunk):
        sl = slice(s, s + chunk)
        p = ctx.model.take(sl)
        sub = ControlContext(
            t_s=ctx.t_s,
            model=p,
            maps=ModeMaps.build(p, ctx.g_s[sl], ctx.t_s),
            g_s=ctx.g_s[sl],
            vin_v=ctx.vin_v[sl],
        )
        fresh = LongHorizonMPC(
            **{
                k: getattr(ctrl, k)
                for k in (
                    "horizon",
                    "blocking",
                    "w_v",
                    "w_i",
                    "w_sw",
                    "load_feedforward",
                    "i_limit_a",
                    "weight_by_length",
                )
            }
        )
        out.append(fresh.enumerate(vc[sl], il[sl], vref[sl], sub)[2])
    return np.concatenate(out)


def path_cost(ctrl, seq, vc, il, vref, ctx):
    """numpy's cost and max excess of the given sequence of each state (index bit j = move j)."""
    maps = ctrl.block_maps(ctx)
    i, v = il.copy(), vc.copy()
    cost, excess, last = np.zeros_like(i), np.full_like(i, -np.inf), None
    for j, m in enumerate(ctrl.blocks):
        i_off, v_off, i_on, v_on = ctrl.successors(i, v, m, ctx, maps)
        u = (seq >> j) & 1
        i_x, v_x = np.where(u == 1, i_on, i_off), np.where(u == 1, v_on, v_off)
        c = ctrl._stage(i, v, i_x, v_x, vref, ctx) * ctrl.move_weights[j]
        if ctrl.w_sw and last is not None:
            c = c + ctrl.w_sw * (u != last)
        cost = cost + c
        if ctrl.i_limit_a is not None:
            excess = np.maximum(excess, i_x - ctrl.i_limit_a)
        i, v, last = i_x, v_x, u
    return cost, excess


@pytest.fixture(scope="module", params=list(PLANT_C))
def states(request):
    return request.param, random_states(PLANT_C[request.param])


@pytest.mark.parametrize("config", list(CONFIGS))
def test_c_search_matches_numpy_enumeration(states, config):
    plant, (vc, il, vref, ctx) = states
    ctrl = LongHorizonMPC(**CONFIGS[config])
    if config in ("voltage_1x20", "long_blocks") and plant == "100uF":
        n_max = max_block_periods(ctx.model, T)
        assert max(ctrl.blocks) > n_max and len(ctrl.block_maps(ctx)["pieces"][max(ctrl.blocks)]) >= 2
    ref = numpy_enumerate(ctrl, vc, il, vref, ctx)
    idx_e, cost_e, nodes_e = mpc_long_c.solve_c(ctrl, vc, il, vref, ctx, "enumerate")
    idx_b, cost_b, nodes_b = mpc_long_c.solve_c(ctrl, vc, il, vref, ctx, "bnb")

    # Branch and bound is the same arithmetic with pruning: identical to full enumeration.
    np.testing.assert_array_equal(idx_b, idx_e)
    np.testing.assert_array_equal(cost_b, cost_e)  # NaN (nothing feasible) in the same places
    assert np.all(nodes_e == 2 ** (ctrl.horizon + 1) - 2)
    ratio = nodes_b.mean() / nodes_e.mean()
    print(f"{plant} {config}: bnb nodes {nodes_b.mean():.1f} / enumerate {nodes_e.mean():.0f} = {ratio:.3f}")
    assert ratio < 1.0

    # C against numpy: exact, except where both sequences cost the same to 1e-9 (a floating tie:
    # C's libm exp in the diode's turn-off search may differ from numpy's exp in the last bit).
    diff = np.flatnonzero(idx_e != ref)
    if diff.size:
        sl = diff
        p = ctx.model.take(sl)
        sub = ControlContext(
            t_s=T, model=p, maps=ModeMaps.build(p, ctx.g_s[sl], T), g_s=ctx.g_s[sl], vin_v=ctx.vin_v[sl]
        )
        fresh = LongHorizonMPC(**CONFIGS[config])
        c_np, x_np = path_cost(fresh, ref[sl], vc[sl], il[sl], vref[sl], sub)
        c_c, x_c = path_cost(fresh, idx_e[sl], vc[sl], il[sl], vref[sl], sub)
        feasible_np, feasible_c = ~(x_np > 0), ~(x_c > 0)
        tie = np.where(
            feasible_np & feasible_c,
            np.abs(c_c - c_np) <= 1e-9 * np.maximum(np.abs(c_np), 1e-300),
            ~feasible_np & ~feasible_c & (np.abs(x_c - x_np) <= 1e-9 * np.maximum(np.abs(x_np), 1e-300)),
        )
        assert tie.all(), f"not a floating tie: states {diff[~tie][:5]}"
        assert diff.size <= 0.002 * vc.size, f"{diff.size} floating ties is more than a handful"
        print(f"{plant} {config}: {diff.size} floating near-ties differ from numpy")


def test_infeasible_fallback_takes_numpy_least_excess():
    # Above the limit with v < vin: the current rises under either switch state, so every
    # sequence exceeds i_limit at its first block end; the least maximum excess is taken.
    vc, il, vref = np.array([60.0, 65.0, 75.0]), np.array([45.0, 41.0, 44.0]), np.array([95.0, 100.0, 90.0])
    g = np.array([0.05, 0.0, 0.5])
    p = PlantParams.broadcast(3, 0.01, 0.1, 0.08)
    ctx = ControlContext(
        t_s=T, model=p, maps=ModeMaps.build(p, g, T), g_s=g, vin_v=np.array([70.0, 70.0, 80.0])
    )
    for kw in (CONFIGS["voltage_1x20"], CONFIGS["mixed_1x5"]):
        ctrl = LongHorizonMPC(**kw)
        d_np, _, idx_np, _ = ctrl.enumerate(vc, il, vref, ctx)
        _, excess = path_cost(ctrl, np.zeros(3, dtype=np.int64), vc, il, vref, ctx)
        assert np.all(excess > 0)  # even all-OFF exceeds: nothing is feasible
        for search in ("enumerate", "bnb"):
            idx, cost, _ = mpc_long_c.solve_c(ctrl, vc, il, vref, ctx, search)
            np.testing.assert_array_equal(idx, idx_np)
            assert np.all(np.isnan(cost))
            np.testing.assert_array_equal(mpc_long_c.decide_c(ctrl, vc, il, vref, ctx, search)[0], d_np)


def test_closed_loop_bnb_equals_enumeration_on_paper_normal():
    plant = dict(vin_v=70.0, l_h=0.01, rl_ohm=0.08, c_f=0.1, fs_hz=20000.0)
    sc = load_scenario("paper_normal", SCENARIO_DIR, ROOT, default_vin_v=70.0).truncated(0.1)
    runs = {
        s: simulate([sc], LongHorizonMPC(horizon=10, blocking=[1, 20], search=s), plant)
        for s in ("bnb", "enumerate")
    }
    s_bnb, s_enum = runs["bnb"].s[:, 0], runs["enumerate"].s[:, 0]
    assert s_bnb.size >= 2001
    np.testing.assert_array_equal(s_bnb, s_enum)
    assert 0 < s_bnb.sum() < s_bnb.size  # it does switch
    assert np.nanmax(runs["bnb"].il_a) <= 40.0


def test_decisions_shapes_and_timing():
    vc, il, vref, ctx = random_states(0.1, n=200, seed=3)
    ctrl = LongHorizonMPC(horizon=6, blocking=[1, 20], search="bnb")
    d = ctrl.decide(vc, il, vref, ctx)
    assert d.dtype == np.float64 and d.shape == (200,) and set(np.unique(d)) <= {0.0, 1.0}
    d2, nodes = mpc_long_c.decide_c(ctrl, vc, il, vref, ctx, "enumerate")
    np.testing.assert_array_equal(d, d2)
    assert nodes.dtype == np.int64 and np.all(nodes == 126)
    t = mpc_long_c.time_decisions(ctrl, vc, il, vref, ctx, "bnb", repeat=2)
    assert t["ns_per_decision"] > 0 and 0 < t["nodes_per_decision"] < 126
    with pytest.raises(ValueError, match="shape"):
        mpc_long_c.decide_c(ctrl, vc[:-1], il, vref, ctx)
    with pytest.raises(ConfigError, match="search"):
        mpc_long_c.decide_c(ctrl, vc, il, vref, ctx, "greedy")
    # Non-contiguous or other-dtype input is converted, not misread.
    wide = np.repeat(vc, 2)[::2]
    np.testing.assert_array_equal(mpc_long_c.decide_c(ctrl, wide, il, vref.tolist(), ctx)[0], d)


def test_missing_compiler_is_one_config_error(monkeypatch):
    monkeypatch.setattr(mpc_long_c, "_lib", None)
    monkeypatch.setattr(mpc_long_c, "_failed", None)
    monkeypatch.setenv("CC", "/nonexistent/boostnet-cc")
    with pytest.raises(ConfigError) as err:
        mpc_long_c._library()
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("expert.search='bnb' is not allowed")
    assert "a C compiler (cc or $CC) for the C search; or search: enumerate" in msg
    with pytest.raises(ConfigError):  # remembered: no second build attempt
        mpc_long_c._library()


class _ReferenceSearch:
    """One state's documented branch and bound, in Python, on numpy's prefix costs.

    Children in order of their key (OFF on ties), a child skipped when the incumbent's key is
    strictly smaller than its bound (equal bounds are kept: a leaf of equal key and lower index may
    lie below), phase 0 on the cost over the feasible sequences, else phase 1 on the least maximum
    excess; nodes count both children of every visited node, over both phases."""

    def __init__(self, prefix, s: int, n: int):
        self.prefix, self.s, self.n, self.nodes = prefix, s, n, 0

    def better(self, key, idx):
        return not self.found or key < self.best or (key == self.best and idx < self.idx)

    def visit(self, j, idx, phase):
        self.nodes += 2
        cost, exc = self.prefix[j + 1]
        kids = [idx, idx + (1 << j)]
        c = [cost[k, self.s] for k in kids]
        e = [exc[k, self.s] for k in kids]
        key = c if phase == 0 else e
        if j == self.n - 1:
            for k, ck, ek in zip(kids, c, e):
                if phase == 1 and self.better(ek, k) or phase == 0 and not ek > 0 and self.better(ck, k):
                    self.found, self.best, self.idx = True, (ek if phase else ck), k
            return
        first = 1 if key[1] < key[0] else 0
        for b in (first, 1 - first):
            if phase == 0 and e[b] > 0 or self.found and key[b] > self.best:
                continue
            self.visit(j + 1, kids[b], phase)

    def solve(self):
        for phase in (0, 1):
            self.found, self.best, self.idx = False, None, None
            self.visit(0, 0, phase)
            if self.found and np.isfinite(self.best):
                break
        return self.idx, self.nodes


def reference_bnb(ctrl, vc, il, vref, ctx):
    """(index, nodes) per state of the documented search (_ReferenceSearch); prefix costs from
    numpy's enumeration at every shorter horizon (a depth-j node's cost is a horizon-j sequence's)."""
    kw = {k: getattr(ctrl, k) for k in ("blocking", "w_v", "w_i", "w_sw", "load_feedforward", "i_limit_a")}
    prefix = [None] + [
        LongHorizonMPC(horizon=j, **kw)._sequences(vc, il, vref, ctx) for j in range(1, ctrl.horizon + 1)
    ]
    out = [_ReferenceSearch(prefix, s, ctrl.horizon).solve() for s in range(vc.size)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_bnb_keeps_subtrees_whose_bound_equals_the_incumbent():
    # Above the limit with v > vin the current falls under OFF: every sequence exceeds i_limit at
    # its first move, and the maximum excess of most sequences is that first value. So many
    # subtrees' bounds equal the incumbent exactly (structural ties, not float luck), and the rule
    # "equal bounds are kept" decides the node count. Also feasible states, where ties are rare.
    vc = np.array([120.0, 110.0, 130.0, 100.0, 95.0, 105.0])
    il = np.array([60.0, 45.0, 50.0, 20.0, 10.0, 30.0])
    vref = np.array([100.0, 100.0, 110.0, 100.0, 100.0, 90.0])
    g = np.array([0.1, 0.0, 0.05, 0.1, 0.2, 0.0])
    p = PlantParams.broadcast(vc.size, 0.01, 0.1, 0.08)
    ctx = ControlContext(t_s=T, model=p, maps=ModeMaps.build(p, g, T), g_s=g, vin_v=np.full(vc.size, 70.0))
    ctrl = LongHorizonMPC(horizon=6, blocking=[1], w_v=1.0, w_i=0.05, i_limit_a=40.0)
    ref_idx, ref_nodes = reference_bnb(ctrl, vc, il, vref, ctx)
    np.testing.assert_array_equal(ref_idx, ctrl.enumerate(vc, il, vref, ctx)[2])  # the oracle is right
    idx, _, nodes = mpc_long_c.solve_c(ctrl, vc, il, vref, ctx, "bnb")
    np.testing.assert_array_equal(idx, ref_idx)
    np.testing.assert_array_equal(nodes, ref_nodes)
    # The case has ties to keep: the first three states are infeasible, and their node counts
    # exceed what pruning ties away would leave (one path down plus its siblings: 2 N per phase).
    assert np.all(ref_nodes[:3] > 2 + 2 * ctrl.horizon), ref_nodes


def test_compiled_folders_of_killed_runs_are_cleaned_at_the_next_build(tmp_path):
    from boostnet.controllers import mpc_long_c

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f"{mpc_long_c.PREFIX}{dead.pid}-abc"
    live = tmp_path / f"{mpc_long_c.PREFIX}{os.getpid()}-abc"
    for d in (stale, live):
        d.mkdir()
        (d / "mpc_long.so").write_bytes(b"x")
    other = tmp_path / "unrelated"
    other.mkdir()
    assert mpc_long_c.clean_stale(str(tmp_path)) == [str(stale)]
    assert not stale.exists() and live.exists() and other.exists()
