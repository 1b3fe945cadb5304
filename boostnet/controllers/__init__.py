"""Controllers of the boost converter behind one batched interface (see base.Controller)."""

import inspect

from .base import ControlContext, Controller
from .fixed import FixedDuty
from .mpc import MPC
from .mpc_long import LongHorizonMPC


def _parameters(cls) -> tuple[str, ...]:
    return tuple(k for k in inspect.signature(cls.__init__).parameters if k != "self")


#: The keys each expert takes: its constructor's parameters, so that no config key is dropped
#: silently (a key of the expert section that is neither one of these nor a selector is refused).
EXPERT_KEYS = _parameters(MPC)
LONG_KEYS = _parameters(LongHorizonMPC)
SELECTORS = ("name", "cost")  # which preset and which expert class


def make_expert(expert_cfg: dict) -> MPC | LongHorizonMPC:
    """The expert MPC from the ``expert`` config group: cost ``voltage`` is the long-horizon
    MPC (expert=mpc_long), the other costs the enumeration MPC. The other expert's keys are
    passed over (the config section holds both kinds, and callers switch the cost of one
    section); a key that neither expert takes is a ConfigError, not silently dropped."""
    from ..errors import ConfigError

    unknown = [k for k in expert_cfg if k not in (*EXPERT_KEYS, *LONG_KEYS, *SELECTORS)]
    if unknown:
        raise ConfigError(
            f"expert.{unknown[0]}",
            expert_cfg[unknown[0]],
            f"a key of an expert: one of {sorted({*EXPERT_KEYS, *LONG_KEYS})}",
        )
    if expert_cfg.get("cost") == "voltage":
        return LongHorizonMPC(**{k: expert_cfg[k] for k in LONG_KEYS if k in expert_cfg})
    return MPC(**{k: expert_cfg[k] for k in EXPERT_KEYS if k in expert_cfg})


__all__ = ["ControlContext", "Controller", "FixedDuty", "LongHorizonMPC", "MPC", "make_expert"]
