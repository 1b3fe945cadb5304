"""Rewards of :class:`boostnet.envs.BoostConverterEnv`, by name (a small registry).

A reward is configured as a name (``"squared_error"``) or a mapping ``{"name": ..., <param>: ...}``;
each is computed on the true state reached by the step (never the noisy measurement) and the
reference in force at that sample:

* ``squared_error``: -(vref - vc)^2  [V^2]
* ``abs_error``: -|vref - vc|  [V]
* ``uppaal``: -((vc - vref)^2 + w_il_v2_per_a |il - il_ref_a|), uppaal-gym's DCDCBoostConverter-v0
  cost (its ``get_dist``: il_ref 0.35 A, weight 1/3 V^2 per A)
* ``squared_error_switching``: -(vref - vc)^2 - w_sw_v2 |u - u_previous| (a price per switching)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

from ..errors import ConfigError, check_number

RewardFn = Callable[[float, float, float, int, int], float]


def _squared_error(vref_v, vc_v, il_a, u, u_prev):
    return -((vref_v - vc_v) ** 2)


def _abs_error(vref_v, vc_v, il_a, u, u_prev):
    return -abs(vref_v - vc_v)


def _uppaal(vref_v, vc_v, il_a, u, u_prev, il_ref_a, w_il_v2_per_a):
    return -((vc_v - vref_v) ** 2 + w_il_v2_per_a * abs(il_a - il_ref_a))


def _switching(vref_v, vc_v, il_a, u, u_prev, w_sw_v2):
    return -((vref_v - vc_v) ** 2) - w_sw_v2 * abs(u - u_prev)


#: name -> (function, its parameters with their defaults)
REWARDS: dict[str, tuple[Callable, dict]] = {
    "squared_error": (_squared_error, {}),
    "abs_error": (_abs_error, {}),
    "uppaal": (_uppaal, {"il_ref_a": 0.35, "w_il_v2_per_a": 1.0 / 3.0}),
    "squared_error_switching": (_switching, {"w_sw_v2": 1.0}),
}


def make_reward(spec) -> RewardFn:
    """The reward function of ``spec``: a registered name, a mapping with ``name`` and parameters,
    or a callable ``f(vref_v, vc_v, il_a, u, u_prev) -> float`` (taken as it is)."""
    if callable(spec):
        return spec
    if isinstance(spec, str):
        name, params = spec, {}
    elif isinstance(spec, dict):
        name = spec.get("name")
        params = {k: v for k, v in spec.items() if k != "name"}
    else:
        raise ConfigError(
            "reward", spec, f"a name from {sorted(REWARDS)}, a mapping with 'name', or a callable"
        )
    if not isinstance(name, str) or name not in REWARDS:
        raise ConfigError("reward", name, f"one of {sorted(REWARDS)}")
    fn, defaults = REWARDS[name]
    unknown = sorted(set(params) - set(defaults), key=str)
    if unknown:
        allowed = f"one of the keys {sorted(defaults)} of reward {name}" if defaults else "no parameters"
        raise ConfigError(f"reward.{unknown[0]}", params[unknown[0]], allowed)
    values = dict(defaults)
    for k, v in params.items():
        values[k] = check_number(f"reward.{k}", v, math.isfinite, "a finite number", kind=numbers.Real)

    def reward(vref_v, vc_v, il_a, u, u_prev):
        return float(fn(vref_v, vc_v, il_a, u, u_prev, **values))

    reward.__name__ = name
    return reward
