"""uppaal-gym's ``DCDCBoostConverter-v0`` (PyPI ``uppaal-gym`` 1.0.1) seen from boostnet.

Its model, read from ``uppaal_gym/envs/dcdc_boost.py``: state (il, vc, R), observation float32
``(il_a, vc_v, load_ohm)``; forward Euler, 10 sub-steps of h = 0.1 on a time scale of 50 us (5 us
each), with L 450 uH, rL 0.3 ohm, C 220 uF, Vin 10 V; in an OFF sub-step the current is updated
first and clipped at 0, and the voltage update uses the new current; with il <= 0 and the switch
OFF only the capacitor discharges. At each step, before integrating, the load R takes an integer
random step in [-30, 30] ohm (redrawn until R stays in [30, 200]), drawn with ``np.random.randint``
(numpy's global generator, which ``reset(seed=...)`` does not seed). Reset: il 0.35 A, vc 15 V,
R 73 ohm. Reward -((vc - 15)^2 + |il - 0.35| / 3), summed in ``env.dist``; terminated when
il leaves [0, 4] A or vc leaves [14.5, 15.5] V; registered with ``max_episode_steps=120``.
"""

from __future__ import annotations

import numpy as np

ENV_ID = "DCDCBoostConverter-v0"
#: Its observation (il, vc, R) -> boostnet's measurements; the reference and input are its constants.
OBS_MAP = {"il_a": 0, "vc_v": 1, "load_ohm": 2, "vref_v": 15.0, "vin_v": 10.0}
SAFE_SET = {"vc_v": (14.5, 15.5), "il_a": (0.0, 4.0)}


def make(max_episode_steps: int = 10_000):
    """The environment through ``gym.make``, its time limit raised from the registered 120 steps."""
    import gymnasium as gym
    import uppaal_gym  # noqa: F401 - registers DCDCBoostConverter-v0

    return gym.make(ENV_ID, max_episode_steps=max_episode_steps)


def seed_load_walk(env, seed: int) -> None:
    """Give ``env`` its own load walk: the draws ``np.random.seed(seed)`` would give it in a run of
    its own, from a ``np.random.RandomState(seed)`` of this instance instead of numpy's global one,
    so several seeded episodes can step side by side. Call it before each episode's reset."""
    base = env.unwrapped
    rs = np.random.RandomState(seed)
    base._get_random_R = lambda: rs.randint(-base.R_fluct, base.R_fluct + 1)


def euler_step(x1, x2, r_ohm, action, l_h=450e-6, rl_ohm=0.3, c_f=220e-6, vin_v=10.0, dtype=np.float64):
    """One environment step of its Euler model at a given load, written out here in ``dtype``
    (``np.float32``: the environment itself, whose state goes through its float32 observation)."""
    f = dtype
    x1, x2, r = f(x1), f(x2), f(r_ohm)
    h, s = 0.1, 1.0 / 0.00005
    for _ in range(10):
        if action == 1:
            x1 += h * ((((-rl_ohm / l_h) * x1) + (vin_v / l_h)) / s)
            x2 += h * ((-(1.0 / (c_f * r)) * x2) / s)
        elif x1 > 0:
            x1 += h * (((-rl_ohm / l_h) * x1 + (-1.0 / l_h) * x2 + (vin_v / l_h)) / s)
            x1 = max(x1, f(0))
            x2 += h * (((1.0 / c_f) * x1 + (-1.0 / (c_f * r)) * x2) / s)
        else:
            x2 += h * (((-1.0 / (c_f * r)) * x2) / s)
    return x1, x2
