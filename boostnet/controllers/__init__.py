"""Controllers of the boost converter behind one batched interface (see base.Controller)."""

from .base import ControlContext, Controller
from .fixed import FixedDuty
from .mpc import MPC

EXPERT_KEYS = ("horizon", "cost", "k_a_per_v", "i_bias_a", "i_max_a", "load_feedforward")


def make_expert(expert_cfg: dict) -> MPC:
    """The expert MPC from the ``expert`` config group."""
    return MPC(**{k: expert_cfg[k] for k in EXPERT_KEYS if k in expert_cfg})


__all__ = ["ControlContext", "Controller", "FixedDuty", "MPC", "make_expert"]
