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


class NetworkBatch(FeatureController):
    """Several networks as one controller, each on its own block of rows: rows
    ``[k S, (k + 1) S)`` of the batch are network ``k``'s (candidate-major, ``S = rows_each``).

    The closed-loop selection runs every candidate on the validation scenarios in one batched
    simulation this way. Each network decides its rows with the same forward pass and threshold
    as :class:`ANNController`.
    """

    def __init__(self, networks: list[dict], features: list[str], rows_each: int, name: str = "candidates"):
        super().__init__(features, name)
        from ..network import forward

        if not networks or rows_each < 1:
            raise ValueError("need at least one network and one row each")
        self._forward = forward
        self.networks = list(networks)
        self.rows_each = int(rows_each)

    def reset(self, ctx: ControlContext) -> None:
        if ctx.batch != len(self.networks) * self.rows_each:
            raise ValueError(
                f"{ctx.batch} rows for {len(self.networks)} networks x {self.rows_each} scenarios"
            )

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        x = np.column_stack(self.feature_values(vc_v, il_a, vref_v, ctx))
        out = np.empty(x.shape[0])
        s = self.rows_each
        for k, a in enumerate(self.networks):
            out[k * s : (k + 1) * s] = self._forward(a, x[k * s : (k + 1) * s]) >= a["threshold"]
        return out
