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


def display_name(ctrl: Controller) -> str:
    """What a controller is called in traces, tables and figures: its ``name`` (set on the instance
    or its class), or its class name where it kept the base class's placeholder."""
    own = getattr(ctrl, "name", None)
    return type(ctrl).__name__ if own is None or own == Controller.name else own


class Named(Controller):
    """A controller written outside the project, run under ``name``, its decisions checked.

    Each period ``decide`` must return one value per scenario of the batch: a switch state 0/1
    (``pwm = False``) or a duty in [0, 1] (``pwm = True``). Anything else ends the run with one
    :class:`~boostnet.errors.SimulationError` line naming the controller, instead of a state that
    silently means something else (a duty of 0.5 read as a switch state, a (B, 1) column).
    """

    def __init__(self, inner: Controller, name: str):
        self.inner, self.name, self.pwm = inner, name, bool(getattr(inner, "pwm", False))
        self._t = 0.0

    def reset(self, ctx: ControlContext) -> None:
        self._t = 0.0
        self.inner.reset(ctx)

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        from ..errors import SimulationError

        d = self.inner.decide(vc_v, il_a, vref_v, ctx)
        try:
            out = np.asarray(d, dtype=float)
        except (TypeError, ValueError):
            out = None
        want = np.shape(vc_v)
        kind = "duties in [0, 1] (pwm = True)" if self.pwm else "switch states 0 or 1 (pwm = False)"
        if out is None or out.shape != want:
            got = f"shape {out.shape}" if out is not None else type(d).__name__
            raise SimulationError(
                f"controller {self.name}: decide returned {got} at t={self._t:.6g} s: expected an array of "
                f"shape {want} (one value per scenario of the batch) of {kind}"
            )
        bad = ~((out >= 0.0) & (out <= 1.0)) if self.pwm else ~((out == 0.0) | (out == 1.0))
        if bad.any():
            raise SimulationError(
                f"controller {self.name}: decide returned {float(out[bad][0]):g} at t={self._t:.6g} s: expected {kind}"
            )
        self._t += ctx.t_s
        return out


def named(ctrl: Controller, name: str | None = None) -> Named:
    """``ctrl`` run under ``name`` (default :func:`display_name`), its decisions checked (:class:`Named`)."""
    return Named(ctrl, display_name(ctrl) if name is None else name)
