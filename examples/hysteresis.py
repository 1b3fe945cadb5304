"""A current-hysteresis controller for the boost converter: an example of your own controller.

The voltage loop asks for an inductor current, the power the load draws at Vref (fed forward from
the measured load and input) plus ``kp_a_per_v`` per volt of error, at most ``i_max_a``; the switch
turns ON below that current minus ``band_a`` and OFF above it plus ``band_a``, and holds between.

    from boostnet.trial import run
    from hysteresis import Hysteresis          # this file on PYTHONPATH or in the current folder
    print(run(["mpc", Hysteresis(band_a=0.5)], "paper_load_double").table())
"""

import numpy as np

from boostnet.controllers.base import Controller


class Hysteresis(Controller):
    name = "hysteresis"  # the name in tables and figures (without it: the class name)

    def __init__(self, band_a: float = 1.0, kp_a_per_v: float = 2.0, i_max_a: float = 40.0):
        if not band_a > 0 or not kp_a_per_v >= 0 or not i_max_a > 0:
            raise ValueError("band_a and i_max_a must be > 0, kp_a_per_v >= 0")
        self.band_a, self.kp, self.i_max_a = float(band_a), float(kp_a_per_v), float(i_max_a)

    def reset(self, ctx):
        self.s = np.zeros(ctx.batch)  # the switch state held inside the band, one per scenario

    def decide(self, vc_v, il_a, vref_v, ctx):
        i_load = vref_v**2 * ctx.g_s / ctx.vin_v  # input current that feeds the load at Vref
        i_ref = np.clip(i_load + self.kp * (vref_v - vc_v), 0.0, self.i_max_a)
        self.s = np.where(il_a < i_ref - self.band_a, 1.0, np.where(il_a > i_ref + self.band_a, 0.0, self.s))
        return self.s
