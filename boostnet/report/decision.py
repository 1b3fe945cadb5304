"""Switching surfaces: the expert MPC's and the networks' decisions on a (v, i) grid at one Vref.

The MPC is called exactly as in closed loop (``decide(v, i, vref, ctx)`` with the exact one-period
mode maps at the chosen load); the networks through ``boostnet.controllers.ann.ANNController``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..controllers import make_expert
from ..controllers.ann import ANNController
from ..controllers.base import ControlContext
from ..plant import ModeMaps, PlantParams


@dataclass
class DecisionMap:
    v: np.ndarray  # (nv,) grid of output voltages (V)
    i: np.ndarray  # (ni,) grid of inductor currents (A)
    vref_v: float
    load_ohm: float
    vin_v: float
    mpc: np.ndarray  # (ni, nv) 0/1
    ann: dict = field(default_factory=dict)  # model -> (ni, nv) 0/1

    def disagreement(self, model: str, v_lim=None, i_lim=None) -> float:
        """Share of grid cells (optionally within v_lim x i_lim) where the model's decision differs."""
        d = self.ann[model] != self.mpc
        if v_lim is not None:
            d = d[:, (self.v >= v_lim[0]) & (self.v <= v_lim[1])]
        if i_lim is not None:
            d = d[(self.i >= i_lim[0]) & (self.i <= i_lim[1]), :]
        return float(d.mean()) if d.size else float("nan")


def context(plant: dict, load_ohm: float, vin_v: float, batch: int) -> ControlContext:
    p = PlantParams.broadcast(batch, plant["l_h"], plant["c_f"], plant["rl_ohm"])
    g = np.full(batch, 0.0 if not np.isfinite(load_ohm) else 1.0 / load_ohm)
    t_s = 1.0 / float(plant["fs_hz"])
    return ControlContext(
        t_s=t_s, model=p, maps=ModeMaps.build(p, g, t_s), g_s=g, vin_v=np.full(batch, float(vin_v))
    )


def decision_map(
    expert_cfg: dict,
    plant: dict,
    networks: dict,
    vref_v: float,
    load_ohm: float,
    vin_v: float,
    v_range: tuple[float, float],
    i_range: tuple[float, float],
    n: int = 240,
) -> DecisionMap:
    v = np.linspace(v_range[0], v_range[1], n)
    i = np.linspace(i_range[0], i_range[1], n)
    V, I = np.meshgrid(v, i)  # rows: current, columns: voltage
    b = V.size
    ctx = context(plant, load_ohm, vin_v, b)
    vr = np.full(b, float(vref_v))
    mpc = make_expert(expert_cfg).decide(V.ravel(), I.ravel(), vr, ctx).reshape(V.shape)
    ann = {}
    for m, net in networks.items():
        ctrl = ANNController(net.arrays, net.features, name=m)
        ann[m] = ctrl.decide(V.ravel(), I.ravel(), vr, ctx).reshape(V.shape)
    return DecisionMap(
        v,
        i,
        float(vref_v),
        float(load_ohm),
        float(vin_v),
        mpc.astype(np.int8),
        {m: a.astype(np.int8) for m, a in ann.items()},
    )
