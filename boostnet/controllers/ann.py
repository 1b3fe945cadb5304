"""A trained network as a closed-loop controller: measured features -> switch state, in numpy.

The network is the common format of ``boostnet.network`` (a d-h-1 tanh net on
mapminmax-scaled inputs; switch ON where the output in target units reaches the threshold).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .base import ControlContext, Controller

# Features a controller can measure, by the names used in samples.parquet.
FEATURES = {
    "vref_v": lambda v, i, vref, ctx: vref,
    "vc_v": lambda v, i, vref, ctx: v,
    "il_a": lambda v, i, vref, ctx: i,
    "vin_v": lambda v, i, vref, ctx: ctx.vin_v,
    "io_a": lambda v, i, vref, ctx: v * ctx.g_s,  # output (load) current
    # v io / Vin: the input current a lossless converter draws at this load, i.e. the expert's load
    # feed-forward term (conf/dataset/general.yaml); a product the net would otherwise have to build.
    "iff_a": lambda v, i, vref, ctx: v * v * ctx.g_s / ctx.vin_v,
}


class FeatureController(Controller):
    """A controller deciding from measured :data:`FEATURES` (in the network's input order)."""

    pwm = False

    def __init__(self, features: list[str], name: str):
        unknown = [f for f in features if f not in FEATURES]
        if unknown:
            raise ConfigError("features", unknown[0], f"one of {sorted(FEATURES)}")
        self.name = name
        self.features = list(features)

    def feature_values(self, vc_v, il_a, vref_v, ctx: ControlContext) -> list[np.ndarray]:
        """One array per feature, in ``self.features`` order."""
        return [FEATURES[f](vc_v, il_a, vref_v, ctx) for f in self.features]


class ANNController(FeatureController):
    def __init__(self, arrays: dict, features: list[str], name: str = "ann"):
        super().__init__(features, name)
        from ..network import forward  # the one numpy forward pass of the project

        self._forward = forward
        self.arrays = arrays

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        x = np.column_stack(self.feature_values(vc_v, il_a, vref_v, ctx))
        return (self._forward(self.arrays, x) >= self.arrays["threshold"]).astype(np.float64)
