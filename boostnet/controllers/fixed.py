"""Open-loop PWM at a fixed duty (the averaged-model oracle's test signal)."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .base import ControlContext, Controller


class FixedDuty(Controller):
    name = "fixed_duty"
    pwm = True

    def __init__(self, duty: float = 0.3):
        if not (0.0 <= float(duty) <= 1.0):
            raise ConfigError("controllers.fixed_duty.duty", duty, "a number in [0, 1]")
        self.duty = float(duty)

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        return np.full(ctx.batch, self.duty)
