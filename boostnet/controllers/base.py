"""The batched controller interface shared by MPC, PI, open-loop and learned controllers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant import ModeMaps, PlantParams


@dataclass
class ControlContext:
    """What a controller may know besides its measurements, per scenario (arrays of shape (B,)).

    ``model`` are the controller's own plant parameters (they may differ from the true plant's),
    ``maps`` their one-period mode maps at the present load, ``g_s`` the load conductance and
    ``vin_v`` the input voltage (both measured quantities on a real converter).
    """

    t_s: float
    model: PlantParams
    maps: ModeMaps
    g_s: np.ndarray
    vin_v: np.ndarray

    @classmethod
    def at(cls, model: PlantParams, g_s, vin_v, t_s: float) -> ControlContext:
        """The context of ``model`` at load conductances ``g_s`` and input voltages ``vin_v`` (B,)."""
        return cls(t_s=t_s, model=model, maps=ModeMaps.build(model, g_s, t_s), g_s=g_s, vin_v=vin_v)

    @property
    def batch(self) -> int:
        return self.model.batch


class Controller:
    """Base class. ``decide`` maps measurements to a switch state (0/1) or, if ``pwm``, a duty."""

    name = "controller"
    pwm = False

    def reset(self, ctx: ControlContext) -> None:
        """Allocate per-scenario state (integrators, ...) for a batch; called before step 0."""

    def decide(
        self, vc_v: np.ndarray, il_a: np.ndarray, vref_v: np.ndarray, ctx: ControlContext
    ) -> np.ndarray:
        raise NotImplementedError
