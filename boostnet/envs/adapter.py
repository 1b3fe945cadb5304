"""Any boostnet controller as the policy of any Gymnasium environment.

:class:`ControllerPolicy` wraps a controller (MPC, ANN, PI, ...: the batched
:class:`~boostnet.controllers.base.Controller` interface) with

* an observation map: the environment's observation (and info) -> what the controller measures,
  ``vref_v``, ``vc_v``, ``il_a``, and what its context needs, ``load_ohm`` (the load its model
  predicts with; a ``g_s`` conductance in siemens may be given instead) and ``vin_v`` (default: the
  model's ``vin_v``). Either a mapping ``key -> source`` where a source is an ``int`` (that index
  of the observation), a ``float`` (a constant), a string ``"info.<name>"`` (``info[name]``) or a
  callable ``f(obs, info)``; or one callable ``f(obs, info) -> {key: value}``.
* a model: the controller's own plant (a plant name, YAML path or mapping, as the environments
  take), which gives its prediction maps and its sample period;
* an action map: the controller's decision -> the environment's action. Default: the switch state
  ``int(d >= 0.5)`` for switching controllers, and for PWM controllers (PI, fixed duty) a
  first-order sigma-delta modulator (the duty's running sum, rounded: the switch is ON in the
  period where the accumulated duty crosses the next integer), so a duty becomes a switch sequence
  of that mean. A callable ``f(decision) -> action`` or a mapping ``{0: a0, 1: a1}`` replaces it.

Batched: an observation of shape (B, d) (a vector environment, or B environments stepped in
lock-step) gives B actions from one ``decide`` call; shape (d,) gives one action.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..controllers.base import ControlContext, Controller
from ..errors import ConfigError
from ..plant import PlantParams
from .config import load_plant

REQUIRED = ("vref_v", "vc_v", "il_a")
OPTIONAL = ("load_ohm", "g_s", "vin_v")
SOURCES = "an observation index (int), a constant (float), 'info.<name>' or a callable f(obs, info)"


class ObservationMap:
    """``obs, info -> {vref_v, vc_v, il_a, g_s, vin_v}`` (arrays of shape (B,)); see the module docstring."""

    def __init__(self, spec, vin_v: float):
        self.vin_v = float(vin_v)
        if callable(spec):
            self.fn, self.sources = spec, None
            return
        if not isinstance(spec, dict):
            raise ConfigError(
                "obs_map", spec, f"a mapping of {list(REQUIRED + OPTIONAL)} to sources, or a callable"
            )
        unknown = sorted(set(spec) - set(REQUIRED + OPTIONAL), key=str)
        if unknown:
            raise ConfigError(
                f"obs_map.{unknown[0]}", spec[unknown[0]], f"one of the keys {list(REQUIRED + OPTIONAL)}"
            )
        missing = [k for k in REQUIRED if k not in spec]
        if not ("load_ohm" in spec) ^ ("g_s" in spec):
            missing.append("load_ohm")
        if missing:
            raise ConfigError(
                f"obs_map.{missing[0]}", None, f"a source ({SOURCES}); exactly one of load_ohm / g_s"
            )
        for k, src in spec.items():
            ok = (
                callable(src)
                or (isinstance(src, numbers.Real) and not isinstance(src, bool))
                or (isinstance(src, str) and src.startswith("info.") and len(src) > 5)
            )
            if not ok:
                raise ConfigError(f"obs_map.{k}", src, SOURCES)
        self.fn, self.sources = None, dict(spec)

    @staticmethod
    def _value(src, obs, info):
        if callable(src):
            return src(obs, info)
        if isinstance(src, numbers.Integral):
            return obs[..., int(src)]
        if isinstance(src, str):
            name = src[5:]
            if isinstance(info, dict) and name in info:
                return info[name]
            raise ConfigError(
                "obs_map", src, f"a key of the environment's info (it has {sorted(info or {})})"
            )
        return float(src)

    def __call__(self, obs, info=None) -> dict[str, np.ndarray]:
        obs = np.asarray(obs, dtype=np.float64)
        batch = 1 if obs.ndim == 1 else obs.shape[0]
        raw = (
            self.fn(obs, info)
            if self.fn is not None
            else {k: self._value(s, obs, info) for k, s in self.sources.items()}
        )
        if self.fn is not None and (
            not isinstance(raw, dict)
            or any(k not in raw for k in REQUIRED)
            or not ("load_ohm" in raw or "g_s" in raw)
        ):
            shown = sorted(raw) if isinstance(raw, dict) else raw
            raise ConfigError(
                "obs_map(obs, info)", shown, f"a mapping with {list(REQUIRED)} and load_ohm or g_s"
            )
        raw = dict(raw)
        if "g_s" not in raw:
            with np.errstate(divide="ignore"):
                r = np.asarray(raw["load_ohm"], dtype=np.float64)
                raw["g_s"] = np.where(np.isinf(r), 0.0, 1.0 / r)
        raw.setdefault("vin_v", self.vin_v)
        return {
            k: np.broadcast_to(np.asarray(raw[k], dtype=np.float64), (batch,)).copy()
            for k in ("vref_v", "vc_v", "il_a", "g_s", "vin_v")
        }


class SigmaDelta:
    """Duty (B,) -> switch states (B,) whose running mean follows the duty (first-order sigma-delta)."""

    def __init__(self):
        self.acc = None

    def reset(self):
        self.acc = None

    def __call__(self, duty: np.ndarray) -> np.ndarray:
        d = np.clip(np.asarray(duty, dtype=np.float64), 0.0, 1.0)
        if self.acc is None or self.acc.shape != d.shape:
            self.acc = np.zeros_like(d)
        self.acc = self.acc + d
        on = self.acc >= 0.5
        self.acc = self.acc - on
        return on.astype(np.int64)


class ControllerPolicy:
    """A boostnet controller acting in a Gymnasium environment: ``policy(obs, info) -> action``.

    Call :meth:`reset` at each episode's start (the controller's state, PI integrators, and the
    modulator start again); the controller's context is built from the first observation.
    """

    def __init__(self, controller: Controller, model, obs_map, action_map=None):
        if not isinstance(controller, Controller):
            raise ConfigError("controller", controller, "a boostnet.controllers Controller")
        self.controller = controller
        self.model = load_plant(model)
        self.t_s = 1.0 / self.model["fs_hz"]
        self.obs_map = (
            obs_map if isinstance(obs_map, ObservationMap) else ObservationMap(obs_map, self.model["vin_v"])
        )
        self.sigma_delta = SigmaDelta() if controller.pwm and action_map is None else None
        if action_map is None or callable(action_map):
            self.action_map = action_map
        elif isinstance(action_map, dict) and set(action_map) == {0, 1}:
            table = dict(action_map)
            self.action_map = lambda d: np.vectorize(table.__getitem__)(np.asarray(d, dtype=np.int64))
        else:
            raise ConfigError(
                "action_map", action_map, "None, a callable f(decision) or a mapping {0: a0, 1: a1}"
            )
        self.ctx: ControlContext | None = None
        self.decision: np.ndarray | None = None

    def reset(self) -> None:
        self.ctx = None
        if self.sigma_delta is not None:
            self.sigma_delta.reset()

    def _context(self, m: dict) -> ControlContext:
        batch = m["vc_v"].shape[0]
        if self.ctx is None or self.ctx.batch != batch:
            keys = ("l_h", "c_f", "rl_ohm")
            params = PlantParams.broadcast(batch, *(self.model[k] for k in keys))
            self.ctx = ControlContext.at(params, m["g_s"].copy(), m["vin_v"].copy(), self.t_s)
            self.controller.reset(self.ctx)
            return self.ctx
        ctx = self.ctx
        changed = np.flatnonzero(m["g_s"] != ctx.g_s)
        if changed.size:
            ctx.g_s[changed] = m["g_s"][changed]
            ctx.maps.update(changed, ctx.model, ctx.g_s, self.t_s)
        ctx.vin_v[:] = m["vin_v"]
        return ctx

    def decide(self, obs, info=None) -> np.ndarray:
        """The controller's raw decisions (B,): switch states or, for a PWM controller, duties."""
        m = self.obs_map(obs, info)
        ctx = self._context(m)
        self.decision = np.asarray(
            self.controller.decide(m["vc_v"], m["il_a"], m["vref_v"], ctx), dtype=np.float64
        )
        return self.decision

    def __call__(self, obs, info=None):
        d = self.decide(obs, info)
        if self.action_map is not None:
            a = self.action_map(d)
        elif self.sigma_delta is not None:
            a = self.sigma_delta(d)
        else:
            a = (d >= 0.5).astype(np.int64)
        a = np.asarray(a)
        return int(a[0]) if np.ndim(obs) == 1 and a.ndim == 1 and a.shape[0] == 1 else a


__all__ = ["ControllerPolicy", "ObservationMap", "SigmaDelta"]
