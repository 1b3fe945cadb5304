"""boostnet's boost converter as a Gymnasium environment: one step = one switching period.

The plant is boostnet's exact per-period flow (:func:`boostnet.plant.step_switch`, DCM included)
of the true plant (the plant config with the scenario's ``plant:`` overrides); the scenario gives
the reference, load and input voltage schedule (events at the period boundary nearest to their
time, as the simulator), the initial state, measurement noise and a one-period computation delay.

* action: ``Discrete(2)``, the switch state of the coming period (1 = ON).
* observation: float32 ``(vref_v, vc_v, il_a)`` as measured (noise included); with
  ``observe_load=True`` a fourth entry ``io_a = vc_v / R_load``, the load current (0 when open).
  Its bounds (where it saturates) are +-2 ``diverge_v`` V and +-200 ``diverge_v`` A.
* reward: :mod:`boostnet.envs.rewards` (by name, on the true state reached and the reference in
  force at that sample).
* terminated: the state left ``safe_set`` (``{"vc_v": [lo, hi], "il_a": [lo, hi]}``, default
  none) or diverged (non-finite, |vc| > ``diverge_v``); truncated: the scenario's end.
* info: the exact float64 state (``vc_v``, ``il_a``), the measurement (``vc_meas_v``, ``il_meas_a``),
  ``vref_v``, ``load_ohm``, ``vin_v``, ``t_s``, ``step`` and (after a step) ``u_applied``.

Seeding: ``reset(seed=...)`` seeds ``np_random``, from which a scenario's ``random_load`` is drawn
(first, at every reset) and then the measurement noise: with ``reset(seed=s)`` both draw what the
pipeline draws at ``seed=s`` (a random load as the simulate stage, noise as ``simulate(seed=s)``).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from ..errors import ConfigError, check_number
from ..plant import ModeMaps, PlantParams, check_resolvable, step_switch
from ..simulation import out_of_range
from .config import load_plant, resolve_scenario
from .rewards import make_reward

ENV_ID = "boostnet/BoostConverter-v0"
SIGNALS = ("vref_v", "load_ohm", "vin_v")


def _conductance(ohm: float) -> float:
    return 0.0 if math.isinf(ohm) else 1.0 / ohm


def check_safe_set(safe_set) -> dict:
    if safe_set is None:
        return {}
    allowed = "None or a mapping {vc_v: [lo, hi], il_a: [lo, hi]} with lo < hi (either key optional)"
    if not isinstance(safe_set, dict) or set(safe_set) - {"vc_v", "il_a"}:
        raise ConfigError("safe_set", safe_set, allowed)
    out = {}
    for k, bounds in safe_set.items():
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise ConfigError(f"safe_set.{k}", bounds, allowed)
        lo, hi = (check_number(f"safe_set.{k}", b, lambda x: True, "a finite number") for b in bounds)
        if not lo < hi:
            raise ConfigError(f"safe_set.{k}", bounds, allowed)
        out[k] = (lo, hi)
    return out


#: diverge_v's upper end: the observation space's bounds are 200 x it, in float32 (max 3.4e38)
MAX_DIVERGE_V = 1e9


class BoostConverterEnv(gym.Env):
    """See the module docstring. ``plant``/``scenario``: names, paths or mappings (boostnet.envs.config)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        plant="paper",
        scenario="paper_normal",
        reward="squared_error",
        observe_load: bool = False,
        safe_set=None,
        diverge_v: float = 1e4,
        duration_s: float | None = None,
        render_mode=None,
    ):
        if render_mode is not None:
            raise ConfigError("render_mode", render_mode, "None (this environment does not render)")
        if not isinstance(observe_load, bool):
            raise ConfigError("observe_load", observe_load, "true or false")
        self.plant = load_plant(plant)
        self.t_s = 1.0 / self.plant["fs_hz"]
        self._scenario_spec = scenario
        self.reward_fn = make_reward(reward)
        self.observe_load = observe_load
        self.safe_set = check_safe_set(safe_set)
        self.diverge_v = check_number(
            "diverge_v",
            diverge_v,
            lambda x: 0 < x <= MAX_DIVERGE_V,
            f"a number in (0, {MAX_DIVERGE_V:g}] V (the observation bounds, 200 x it, stay finite)",
        )
        self.duration_s = (
            None
            if duration_s is None
            else check_number("duration_s", duration_s, lambda x: x > 0, "a finite number > 0")
        )
        self.scenario = self._scenario(np.random.default_rng(0))  # checked now: bad ones fail here
        self.action_space = gym.spaces.Discrete(2)
        # Finite bounds (a measurement's range): twice the divergence bound; observations saturate there.
        high = np.array([2, 2, 200, 200][: 4 if observe_load else 3], dtype=np.float64) * self.diverge_v
        low = -high
        low[0] = 0.0
        self.observation_space = gym.spaces.Box(
            low.astype(np.float32), high.astype(np.float32), dtype=np.float32
        )
        self._k = None

    # --- scenario ---------------------------------------------------------------------------------
    def _scenario(self, rng):
        sc = resolve_scenario(self._scenario_spec, rng, self.plant["vin_v"])
        if self.duration_s is not None:
            sc = sc.truncated(self.duration_s)
        self.n_steps = sc.check_timing(self.plant["fs_hz"], f"scenario {sc.name}")
        return sc

    def _events(self, sc) -> dict[int, list[tuple[str, float]]]:
        """{period boundary k: [(signal, value)]}, each event at the boundary nearest to its time."""
        events: dict[int, list[tuple[str, float]]] = {}
        for signal in SIGNALS:
            steps = getattr(sc, signal)
            for t, value in zip(steps.time_s[1:], steps.value[1:]):
                events.setdefault(int(round(t / self.t_s)), []).append((signal, float(value)))
        return events

    def _apply(self, k: int) -> None:
        changed = False
        for signal, value in self._schedule.get(k, ()):
            self._inputs[signal] = value
            changed |= signal == "load_ohm"
        if changed:
            self._g[0] = _conductance(self._inputs["load_ohm"])
            self._maps = ModeMaps.build(self._true, self._g, self.t_s)
        self._vin[0] = self._inputs["vin_v"]

    # --- measurement ------------------------------------------------------------------------------
    def _measure(self) -> None:
        vc, il = float(self._vc[0]), float(self._il[0])
        if self._noisy:  # both drawn, vc first, as boostnet.simulation.simulate draws them
            vc += self._sigma[0] * float(self.np_random.standard_normal(1)[0])
            il += self._sigma[1] * float(self.np_random.standard_normal(1)[0])
        self._meas = (vc, il)

    def _obs(self) -> np.ndarray:
        vc, il = self._meas
        row = [self._inputs["vref_v"], vc, il]
        if self.observe_load:
            row.append(vc * self._g[0])
        space = self.observation_space
        return np.clip(np.nan_to_num(np.array(row, dtype=np.float64)), space.low, space.high).astype(
            np.float32
        )

    def _info(self) -> dict:
        return {
            "step": self._k,
            "t_s": self._k * self.t_s,
            "vc_v": float(self._vc[0]),
            "il_a": float(self._il[0]),
            "vc_meas_v": self._meas[0],
            "il_meas_a": self._meas[1],
            **self._inputs,
        }

    # --- Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        sc = self.scenario = self._scenario(self.np_random)
        keys = ("l_h", "c_f", "rl_ohm")
        true = sc.true_plant(self.plant)  # absolute entries, or *_scale factors of the plant's
        self._true = PlantParams.broadcast(1, *(true[k] for k in keys))
        check_resolvable(self._true, self.t_s)
        self._schedule = self._events(sc)
        self._inputs = {s: float(getattr(sc, s).value[0]) for s in SIGNALS}
        self._g = np.array([_conductance(self._inputs["load_ohm"])])
        self._vin = np.array([self._inputs["vin_v"]])
        self._maps = ModeMaps.build(self._true, self._g, self.t_s)
        self._vc = np.array([sc.initial.get("vc_v", self._inputs["vin_v"])], dtype=np.float64)
        self._il = np.array([sc.initial.get("il_a", 0.0)], dtype=np.float64)
        self._sigma = (sc.noise.get("vc_v", 0.0), sc.noise.get("il_a", 0.0))
        self._noisy = self._sigma[0] > 0 or self._sigma[1] > 0
        self._delay = sc.delay_periods > 0
        self._pending = 0
        self._u_prev = 0
        self._k = 0
        self._ended = False
        self._measure()
        return self._obs(), self._info()

    def step(self, action):
        if self._k is None:
            raise RuntimeError("BoostConverterEnv.step before reset()")
        if self._ended:
            raise RuntimeError(
                "BoostConverterEnv.step after the episode ended (terminated or truncated): reset() first"
            )
        if not self.action_space.contains(action):
            raise ValueError(f"action={action!r} is not allowed: expected 0 or 1 (switch OFF / ON)")
        a = int(action)
        u = self._pending if self._delay else a
        self._pending = a
        self._il, self._vc = step_switch(
            self._il, self._vc, np.array([float(u)]), self._vin, self._maps, self._true, self._g, self.t_s
        )
        self._k += 1
        self._apply(self._k)
        self._measure()
        vc, il = float(self._vc[0]), float(self._il[0])
        diverged = bool(out_of_range(vc, il, self.diverge_v))
        unsafe = any(not lo <= {"vc_v": vc, "il_a": il}[k] <= hi for k, (lo, hi) in self.safe_set.items())
        reward = -math.inf if diverged else self.reward_fn(self._inputs["vref_v"], vc, il, u, self._u_prev)
        reward = float(reward)
        if math.isnan(reward):  # never 0.0, the best score of every shipped reward: the worst
            reward = -math.inf
        self._u_prev = u
        terminated = diverged or unsafe
        truncated = not terminated and self._k >= self.n_steps
        self._ended = terminated or truncated
        info = {**self._info(), "u_applied": u, "diverged": diverged, "safe": not unsafe}
        return self._obs(), float(np.nan_to_num(reward)), terminated, truncated, info
