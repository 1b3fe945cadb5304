"""Finite-control-set MPC of the boost converter by enumeration of all 2^N switch sequences.

Prediction uses the controller's own model (``ControlContext.maps``: the exact one-period maps
of each switch state at the measured load and input voltage), the diode's discontinuous mode
included as the plant handles it (:func:`boostnet.plant.off_block`).

Costs:
* ``paper_literal`` - eq. (6) read as the text says, J = sum_j (Vref - v(k+j))^2. It never
  boosts: turning the switch on lowers v(k+1) (non-minimum phase), so the optimum is always OFF.
* ``current_reference`` - J = sum_j (i_ref - i(k+j))^2 with
  i_ref = clip(K (Vref - v) + b, 0, I_max) from the (predicted) voltage one step earlier;
  b = ``i_bias_a``, or the load feed-forward v^2 g / Vin (input current of a lossless
  converter at that load) when ``load_feedforward`` is set.
Ties go to switch OFF.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError, check_number
from ..plant import off_block, off_current
from .base import ControlContext, Controller

COSTS = ("current_reference", "paper_literal")


class MPC(Controller):
    name = "mpc"
    pwm = False

    def __init__(
        self,
        horizon: int = 1,
        cost: str = "current_reference",
        k_a_per_v: float = 10.0,
        i_bias_a: float = 6.5,
        i_max_a: float = 40.0,
        load_feedforward: bool = False,
    ):
        if not isinstance(horizon, int) or isinstance(horizon, bool) or not 1 <= horizon <= 10:
            raise ConfigError("horizon", horizon, "an integer in 1..10 (2^N sequences are enumerated)")
        if not isinstance(cost, str) or cost not in COSTS:
            raise ConfigError("cost", cost, f"one of {list(COSTS)}")
        k_a_per_v = check_number("k_a_per_v", k_a_per_v, lambda x: x > 0, "a finite number > 0")
        i_bias_a = check_number("i_bias_a", i_bias_a, lambda x: True, "a finite number")
        i_max_a = check_number("i_max_a", i_max_a, lambda x: x > 0, "a finite number > 0")
        if not isinstance(load_feedforward, bool):
            raise ConfigError("load_feedforward", load_feedforward, "true or false")
        self.horizon, self.cost = horizon, cost
        self.k_a_per_v, self.i_bias_a, self.i_max_a = float(k_a_per_v), float(i_bias_a), float(i_max_a)
        self.load_feedforward = bool(load_feedforward)

    def _i_ref(self, v, vref, ctx):
        bias = v * v * ctx.g_s / ctx.vin_v if self.load_feedforward else self.i_bias_a
        # np.minimum(np.maximum(.)) is np.clip's arithmetic without its Python wrapper (hot path)
        return np.minimum(np.maximum(self.k_a_per_v * (vref - v) + bias, 0.0), self.i_max_a)

    def _branches(self, i, v, ctx):
        """Both successors of each state: (i_off, v_off, i_on, v_on), the plant's own steps."""
        m = ctx.maps
        i_on, v_on = m.predict_on(i, v, ctx.vin_v)
        i_off, v_off = off_block(i, v, 1, ctx.vin_v, m.table, ctx.model, ctx.g_s, ctx.t_s)
        return i_off, v_off, i_on, v_on

    def _stage(self, i, v, vref, ctx):
        """Both successors of each state and their stage costs: (i_off, v_off, i_on, v_on, c_off, c_on)."""
        i_off, v_off, i_on, v_on = self._branches(i, v, ctx)
        if self.cost == "current_reference":
            i_ref = self._i_ref(v, vref, ctx)
            return i_off, v_off, i_on, v_on, (i_ref - i_off) ** 2, (i_ref - i_on) ** 2
        return i_off, v_off, i_on, v_on, (vref - v_off) ** 2, (vref - v_on) ** 2

    def _one_step_costs(self, il_a, vc_v, vref_v, ctx):
        """(c_off, c_on) of N = 1. The current-reference cost needs the successors' currents only:
        :func:`off_current` gives the OFF one without the diode's zero search (the same bits)."""
        if self.cost != "current_reference":
            return self._stage(il_a, vc_v, vref_v, ctx)[4:]
        m = ctx.maps
        i_off = off_current(il_a, vc_v, ctx.vin_v, m)
        i_on = m.on_ai * il_a + ctx.vin_v * m.on_bi
        i_ref = self._i_ref(vc_v, vref_v, ctx)
        return (i_ref - i_off) ** 2, (i_ref - i_on) ** 2

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        if self.horizon == 1:
            j_off, j_on = self._one_step_costs(il_a, vc_v, vref_v, ctx)
            return (j_on < j_off).astype(np.float64)
        return self._enumerate(vc_v, il_a, vref_v, ctx)

    def first_move_costs(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        """(B, 2): the cost of the best sequence that starts OFF (column 0) and ON (column 1): what a
        decision other than the expert's own costs it (the report's cost gap of an imitator)."""
        if self.horizon == 1:
            return np.column_stack(self._one_step_costs(il_a, vc_v, vref_v, ctx))
        cost = self._costs(vc_v, il_a, vref_v, ctx)
        return np.column_stack([cost[0::2].min(axis=0), cost[1::2].min(axis=0)])

    def _costs(self, vc_v, il_a, vref_v, ctx):
        """Costs of all 2^N sequences, shape (M, B); a child's index is parent + M * branch
        (branch 0 = OFF, 1 = ON)."""
        i, v = il_a[None, :], vc_v[None, :]
        cost = np.zeros_like(i)
        for _ in range(self.horizon):
            i_off, v_off, i_on, v_on, c_off, c_on = self._stage(i, v, vref_v, ctx)
            cost = np.concatenate([cost + c_off, cost + c_on])
            i = np.concatenate([i_off, i_on])
            v = np.concatenate([v_off, v_on])
        return cost

    def _enumerate(self, vc_v, il_a, vref_v, ctx):
        # The first move of final sequence m is m % 2 (see _costs).
        best = np.argmin(self._costs(vc_v, il_a, vref_v, ctx), axis=0)  # lowest index on ties -> OFF first
        return (best % 2).astype(np.float64)
