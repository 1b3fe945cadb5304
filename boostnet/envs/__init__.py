"""boostnet in Gymnasium, both ways (optional: ``pip install -e '.[peers]'``).

* :class:`BoostConverterEnv`, registered as ``boostnet/BoostConverter-v0`` on ``import boostnet.envs``::

      import gymnasium as gym, boostnet.envs
      env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario="paper_normal")
      obs, info = env.reset(seed=0)

* :class:`ControllerPolicy`: a boostnet controller (MPC, ANN, PI) as the policy of any Gymnasium
  environment, given an observation map (``boostnet.envs.uppaal.OBS_MAP`` for uppaal-gym's
  ``DCDCBoostConverter-v0``).

``import boostnet`` and the pipeline never import this package: gymnasium stays optional.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - exercised where gymnasium is missing
    raise ImportError("boostnet.envs needs gymnasium: pip install -e '.[peers]'") from exc

from .adapter import ControllerPolicy, ObservationMap, SigmaDelta
from .boost_env import ENV_ID, BoostConverterEnv
from .rewards import REWARDS, make_reward

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="boostnet.envs.boost_env:BoostConverterEnv")

__all__ = [
    "ENV_ID",
    "REWARDS",
    "BoostConverterEnv",
    "ControllerPolicy",
    "ObservationMap",
    "SigmaDelta",
    "make_reward",
]
