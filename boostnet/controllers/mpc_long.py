"""Long-horizon direct voltage FCS-MPC (``expert=mpc_long``): the paper's voltage cost over a
prediction span long enough for the boost converter's non-minimum-phase response.

The paper's cost sum (Vref - v)^2 never boosts at N <= 10 periods (0.5 ms): switching ON first
lowers v, and the gain shows only after ~1 ms (the right-half-plane zero near 1080 rad/s).
Enumerating 2^N sequences over such spans is out of reach, so the horizon is *move blocked*:
move j holds the switch for ``blocks[j]`` periods (``blocking`` = [1, 20]: the first move one
period, every later move 20). Each move's successor state is the plant's exact map over its
block: ON in closed form, OFF by :func:`boostnet.plant.off_block` (the plant's one-period steps
composed, the diode's DCM included as the plant handles it). The 2^N sequences are enumerated
batched over states (``search: enumerate``), or searched by depth-first branch and bound in C
(``search: bnb``, :mod:`boostnet.controllers.mpc_long_c`), which returns the same decision.

Cost of a sequence, summed over the block ends j = 1..N:
    n_j (w_v (Vref - v_j)^2 + w_i (i_ref(v_{j-1}) - i_j)^2) + w_sw [u_j != u_{j-1}] (j > 1)
with n_j = blocks[j] when ``weight_by_length`` (the rectangle rule of the cost's integral over the
span, so the one-period first move does not weigh as much as a 20-period block), else 1 (the
paper's cost taken at the block ends), and i_ref = clip(K (Vref - v) + b, 0, I_max) as in :class:`~boostnet.controllers.mpc.MPC`
(the switching term counts changes inside the sequence only, so the decision stays a function of
(Vref, v, i)). ``i_limit_a`` is a hard constraint: a sequence whose current exceeds it at any
block end is infeasible (when every sequence is, the one with the smallest excess is taken).
Ties go to switch OFF. With ``blocking: [1]``, no limit and (w_v, w_i) = (1, 0) or (0, 1) this is
:class:`MPC` with cost ``paper_literal`` or ``current_reference``, decision for decision.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import ConfigError, check_number
from ..plant import max_block_periods, off_block, off_table, on_coeffs
from .base import ControlContext, Controller

SEARCHES = ("enumerate", "bnb")
MAX_HORIZON = 14  # 2^14 sequences per state: the batched enumeration's memory grows as 2^N
MAX_BLOCK_PERIODS = 2000


def expand_blocks(horizon: int, blocking) -> list[int]:
    """Block lengths of the N moves: ``blocking`` then its last entry repeated."""
    return [int(b) for b in blocking] + [int(blocking[-1])] * (horizon - len(blocking))


class LongHorizonMPC(Controller):
    name = "mpc"
    pwm = False

    def __init__(
        self,
        horizon: int = 10,
        blocking=(1, 20),
        w_v: float = 1.0,
        w_i: float = 0.0,
        w_sw: float = 0.0,
        k_a_per_v: float = 10.0,
        i_bias_a: float = 6.5,
        i_max_a: float = 40.0,
        load_feedforward: bool = False,
        i_limit_a: float | None = 40.0,
        search: str = "enumerate",
        weight_by_length: bool = False,
    ):
        if not isinstance(horizon, int) or isinstance(horizon, bool) or not 1 <= horizon <= MAX_HORIZON:
            raise ConfigError("horizon", horizon, f"an integer in 1..{MAX_HORIZON} (2^N sequences)")
        if (
            not isinstance(blocking, (list, tuple))
            or not 1 <= len(blocking) <= horizon
            or any(
                isinstance(b, bool) or not isinstance(b, numbers.Integral) or not 1 <= b <= MAX_BLOCK_PERIODS
                for b in blocking
            )
        ):
            raise ConfigError(
                "blocking",
                blocking,
                f"a list of 1..horizon integers in 1..{MAX_BLOCK_PERIODS} (periods per move; the last repeats)",
            )
        w = {}
        for key, val in (("w_v", w_v), ("w_i", w_i), ("w_sw", w_sw)):
            w[key] = check_number(key, val, lambda x: x >= 0, "a finite number >= 0")
        if w["w_v"] == 0 and w["w_i"] == 0:
            raise ConfigError("w_v", w_v, "a number > 0 (or w_i > 0): the cost needs a tracking term")
        self.k_a_per_v = check_number("k_a_per_v", k_a_per_v, lambda x: x > 0, "a finite number > 0")
        self.i_bias_a = check_number("i_bias_a", i_bias_a, lambda x: True, "a finite number")
        self.i_max_a = check_number("i_max_a", i_max_a, lambda x: x > 0, "a finite number > 0")
        if not isinstance(load_feedforward, bool):
            raise ConfigError("load_feedforward", load_feedforward, "true or false")
        if i_limit_a is not None:
            i_limit_a = check_number("i_limit_a", i_limit_a, lambda x: x > 0, "null or a finite number > 0")
        if not isinstance(weight_by_length, bool):
            raise ConfigError("weight_by_length", weight_by_length, "true or false")
        if not isinstance(search, str) or search not in SEARCHES:
            raise ConfigError("search", search, f"one of {list(SEARCHES)}")
        self.horizon, self.blocking = horizon, [int(b) for b in blocking]
        self.blocks = expand_blocks(horizon, blocking)
        self.w_v, self.w_i, self.w_sw = float(w["w_v"]), float(w["w_i"]), float(w["w_sw"])
        self.k_a_per_v, self.i_bias_a, self.i_max_a = map(
            float, (self.k_a_per_v, self.i_bias_a, self.i_max_a)
        )
        self.load_feedforward = load_feedforward
        self.i_limit_a = None if i_limit_a is None else float(i_limit_a)
        self.search = search
        self.weight_by_length = weight_by_length
        self.move_weights = [float(m) if weight_by_length else 1.0 for m in self.blocks]
        self._maps = None

    # --- prediction model -------------------------------------------------------------------
    def span_s(self, t_s: float) -> float:
        """The prediction span: all blocks together."""
        return sum(self.blocks) * t_s

    def reset(self, ctx: ControlContext) -> None:
        self._maps = None

    def block_maps(self, ctx: ControlContext) -> dict:
        """Per block length: the ON coefficients and the OFF pieces (lengths, table), for the
        present load; rebuilt when the load changes (the simulator updates ``ctx.g_s`` in place)."""
        if self._maps is not None and np.array_equal(self._maps["g"], ctx.g_s):
            return self._maps
        p, g, t_s = ctx.model, ctx.g_s, ctx.t_s
        n_max = max_block_periods(p, t_s)
        lengths = sorted(set(self.blocks))
        longest = min(n_max, max(lengths))
        table = off_table(longest, p, g, t_s)
        # One-period rows from the controller's own one-period maps, so that blocking [1] is the
        # enumeration MPC bit for bit.
        for x, row in zip(table, ctx.maps.off):
            x[1] = row
        on = {}
        for m in lengths:
            if m == 1:
                on[m] = (ctx.maps.on_ai, ctx.maps.on_bi, ctx.maps.on_av)
            else:
                on[m] = on_coeffs(np.full(p.batch, m * t_s), p, g)
        pieces = {m: [n_max] * (m // n_max) + ([m % n_max] if m % n_max else []) for m in lengths}
        self._maps = {"g": ctx.g_s.copy(), "on": on, "pieces": pieces, "table": table, "n_max": n_max}
        return self._maps

    def successors(self, i, v, m: int, ctx: ControlContext, maps: dict | None = None):
        """Both successors of each state over a block of m periods: (i_off, v_off, i_on, v_on)."""
        maps = self.block_maps(ctx) if maps is None else maps
        a_i, b_i, a_v = maps["on"][m]
        i_on, v_on = a_i * i + ctx.vin_v * b_i, a_v * v
        i_off, v_off = i, v
        for n in maps["pieces"][m]:
            i_off, v_off = off_block(i_off, v_off, n, ctx.vin_v, maps["table"], ctx.model, ctx.g_s, ctx.t_s)
        return i_off, v_off, i_on, v_on

    def _i_ref(self, v, vref, ctx):
        bias = v * v * ctx.g_s / ctx.vin_v if self.load_feedforward else self.i_bias_a
        return np.clip(self.k_a_per_v * (vref - v) + bias, 0.0, self.i_max_a)

    def _stage(self, i, v, i_x, v_x, vref, ctx):
        c = 0.0
        if self.w_v:
            c = c + self.w_v * (vref - v_x) ** 2
        if self.w_i:
            c = c + self.w_i * (self._i_ref(v, vref, ctx) - i_x) ** 2
        return c

    # --- decisions ----------------------------------------------------------------------------
    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        if self.search == "bnb":
            from .mpc_long_c import decide_bnb

            return decide_bnb(self, vc_v, il_a, vref_v, ctx)
        return self.enumerate(vc_v, il_a, vref_v, ctx)[0]

    def first_move_costs(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        """(B, 2): the cost of the best sequence that starts OFF (column 0) and ON (column 1), a
        sequence over the current limit counting as infinite (by full enumeration): what a decision
        other than the expert's own costs it (the report's cost gap of an imitator)."""
        cost, excess = self._sequences(vc_v, il_a, vref_v, ctx)
        key = cost if excess is None else np.where(excess > 0.0, np.inf, cost)
        return np.column_stack([key[0::2].min(axis=0), key[1::2].min(axis=0)])

    def _sequences(self, vc_v, il_a, vref_v, ctx: ControlContext):
        """(cost, excess over the current limit or None) of every sequence, shape (M, B); a child's
        index is parent + M * branch (branch 0 = OFF, 1 = ON), so the first move of sequence m is m % 2."""
        maps = self.block_maps(ctx)
        i, v = il_a[None, :], vc_v[None, :]
        cost = np.zeros_like(i)
        excess = np.full_like(i, -np.inf)
        last = None
        for j, m in enumerate(self.blocks):
            i_off, v_off, i_on, v_on = self.successors(i, v, m, ctx, maps)
            c_off = self._stage(i, v, i_off, v_off, vref_v, ctx)
            c_on = self._stage(i, v, i_on, v_on, vref_v, ctx)
            if self.weight_by_length:
                c_off, c_on = c_off * self.move_weights[j], c_on * self.move_weights[j]
            if self.w_sw and last is not None:
                c_off = c_off + self.w_sw * last
                c_on = c_on + self.w_sw * (1.0 - last)
            cost = np.concatenate([cost + c_off, cost + c_on])
            if self.i_limit_a is not None:
                lim = self.i_limit_a
                excess = np.concatenate([np.maximum(excess, i_off - lim), np.maximum(excess, i_on - lim)])
            last = np.concatenate([np.zeros(i.shape[0]), np.ones(i.shape[0])])[:, None]
            i = np.concatenate([i_off, i_on])
            v = np.concatenate([v_off, v_on])
        return cost, (excess if self.i_limit_a is not None else None)

    def enumerate(self, vc_v, il_a, vref_v, ctx: ControlContext):
        """Full enumeration: (decision, cost of the chosen sequence, its index, sequences evaluated)."""
        cost, excess = self._sequences(vc_v, il_a, vref_v, ctx)
        if excess is not None:
            key = np.where(excess > 0.0, np.inf, cost)
            best = np.argmin(key, axis=0)  # lowest index on ties -> OFF first
            none = ~np.isfinite(key[best, np.arange(key.shape[1])])
            if none.any():
                best = np.where(none, np.argmin(excess, axis=0), best)
        else:
            best = np.argmin(cost, axis=0)
        cols = np.arange(cost.shape[1])
        return (best % 2).astype(np.float64), cost[best, cols], best, cost.shape[0]
