"""Controllers of the boost converter behind one batched interface (see base.Controller)."""

from .base import ControlContext, Controller
from .fixed import FixedDuty
from .mpc import MPC
from .mpc_long import LongHorizonMPC

EXPERT_KEYS = ("horizon", "cost", "k_a_per_v", "i_bias_a", "i_max_a", "load_feedforward")
LONG_KEYS = ("horizon", "blocking", "w_v", "w_i", "w_sw", "k_a_per_v", "i_bias_a", "i_max_a")
LONG_KEYS += ("load_feedforward", "i_limit_a", "search", "weight_by_length")


def make_expert(expert_cfg: dict) -> MPC | LongHorizonMPC:
    """The expert MPC from the ``expert`` config group: cost ``voltage`` is the long-horizon
    MPC (expert=mpc_long), the other costs the enumeration MPC."""
    if expert_cfg.get("cost") == "voltage":
        return LongHorizonMPC(**{k: expert_cfg[k] for k in LONG_KEYS if k in expert_cfg})
    return MPC(**{k: expert_cfg[k] for k in EXPERT_KEYS if k in expert_cfg})


__all__ = ["ControlContext", "Controller", "FixedDuty", "LongHorizonMPC", "MPC", "make_expert"]
