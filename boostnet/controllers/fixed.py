"""Open-loop PWM at a fixed duty (the averaged-model oracle's test signal)."""

from __future__ import annotations

import numpy as np

from ..errors import check_number
from .base import ControlContext, Controller


class FixedDuty(Controller):
    name = "fixed_duty"
    pwm = True

    def __init__(self, duty: float = 0.3):
        self.duty = check_number("duty", duty, lambda x: 0.0 <= x <= 1.0, "a number in [0, 1]")

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        return np.full(ctx.batch, self.duty)
