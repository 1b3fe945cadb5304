"""Closed-loop simulation of a batch of scenarios with one controller, vectorised over scenarios.

Every scenario of the batch advances in lock-step, one switching period per loop iteration; the
loop body is a fixed number of numpy operations on arrays of shape (B,), so the cost per
scenario-period falls as B grows. Scenario inputs (reference, load, input voltage) change only
at event steps, where the affected scenarios' one-period mode maps are recomputed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .controllers.base import ControlContext, Controller
from .errors import SimulationError
from .plant import ModeMaps, PlantParams, check_resolvable, step_pwm, step_switch
from .scenario import Scenario

#: The columns of the evaluate stage's ``traces.parquet`` (after controller, scenario, t_s).
TRACE_COLUMNS = ("vref_v", "vc_v", "il_a", "s", "load_ohm")


@dataclass
class RunResult:
    """Traces of shape (n+1, B) at the sample instants t_s = k T (k = 0..n).

    ``s`` is the applied switch state (or duty) in period k, ``decision`` the controller's output
    at sample k (they differ only with a computation delay), ``vc_meas_v``/``il_meas_a`` what the
    controller saw (noise included). Scenarios shorter than the batch are NaN after their end.
    """

    scenarios: list[Scenario]
    controller: str
    t_s: np.ndarray
    vref_v: np.ndarray
    vc_v: np.ndarray
    il_a: np.ndarray
    s: np.ndarray
    decision: np.ndarray
    load_ohm: np.ndarray
    vin_v: np.ndarray
    vc_meas_v: np.ndarray
    il_meas_a: np.ndarray
    n_steps: np.ndarray
    diverged: np.ndarray
    diverged_at_s: np.ndarray
    agree: np.ndarray | None = None
    shadow_decision: np.ndarray | None = None
    final: dict = field(default_factory=dict)

    def samples(self, b: int) -> int:
        """Number of samples of scenario ``b`` (``n_steps[b] + 1``; the batch's longer rows are NaN)."""
        return int(self.n_steps[b]) + 1

    def trace(
        self,
        b: int,
        columns=TRACE_COLUMNS,
        *,
        every: int = 1,
        controller: str | None = None,
        ids: bool = True,
    ) -> pd.DataFrame:
        """Scenario ``b``'s traces as a frame: ``controller, scenario, t_s, *columns``.

        Every ``every``-th sample from sample 0 up to the scenario's own end. ``columns``: any of
        the (n+1, B) fields (``agree``, ``shadow_decision`` too when recorded). ``controller``
        names the rows (default: the run's controller); ``ids=False`` leaves out controller and
        scenario (``t_s`` and the columns only).
        """
        k = np.arange(0, self.samples(b), int(every))
        head = (
            {
                "controller": self.controller if controller is None else controller,
                "scenario": self.scenarios[b].name,
            }
            if ids
            else {}
        )
        return pd.DataFrame({**head, "t_s": self.t_s[k], **{c: getattr(self, c)[k, b] for c in columns}})

    def traces(self, columns=TRACE_COLUMNS, *, every: int = 1, controller: str | None = None) -> pd.DataFrame:
        """:meth:`trace` of every scenario, scenario-major (long form, a fresh RangeIndex)."""
        return pd.concat(
            [self.trace(b, columns, every=every, controller=controller) for b in range(len(self.scenarios))],
            ignore_index=True,
        )

    def metrics(self, b: int | None = None, **options) -> pd.DataFrame:
        """Long-form metrics (controller, scenario, segment, metric, value) of scenario ``b`` or of
        all; ``options`` as :func:`boostnet.metrics.result_metrics` (pwm, band, steady window, ...)."""
        from .metrics import result_metrics

        return result_metrics(self, b, **options)


def _schedule(scenarios: list[Scenario], t_s: float):
    """Per-step changes: {k: [(signal, scenario index array, values array)]}."""
    changes: dict[int, list] = {}
    for signal in ("vref_v", "load_ohm", "vin_v"):
        per_k: dict[int, tuple[list, list]] = {}
        for b, sc in enumerate(scenarios):
            steps = getattr(sc, signal)
            for t, val in zip(steps.time_s[1:], steps.value[1:]):
                k = int(round(t / t_s))
                per_k.setdefault(k, ([], []))
                per_k[k][0].append(b)
                per_k[k][1].append(val)
        for k, (idx, vals) in per_k.items():
            changes.setdefault(k, []).append((signal, np.array(idx), np.array(vals, dtype=np.float64)))
    return changes


def _conductance(ohm: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.where(np.isinf(ohm), 0.0, 1.0 / ohm)


def plant_batch(scenarios: list[Scenario], model: dict) -> tuple[PlantParams, PlantParams]:
    """(true, model) parameters per scenario: the scenario's ``plant:`` overrides the model's
    (absolute values, or ``*_scale`` factors of the model's)."""
    b = len(scenarios)
    keys = ("l_h", "c_f", "rl_ohm")
    plants = [sc.true_plant(model) for sc in scenarios]
    true = {k: np.array([p[k] for p in plants], dtype=np.float64) for k in keys}
    return PlantParams(**true), PlantParams.broadcast(b, *(model[k] for k in keys))


def simulate(
    scenarios: list[Scenario],
    controller: Controller,
    model: dict,
    *,
    shadow: Controller | None = None,
    seed: int = 0,
    record: bool = True,
    on_diverge: str = "raise",
    diverge_v: float = 1e4,
    progress: bool = False,
) -> RunResult:
    """Run ``controller`` in closed loop on every scenario of the batch.

    model: the controllers' plant parameters (``l_h``, ``c_f``, ``rl_ohm``, ``fs_hz``).
    shadow: a second controller asked at every step at the same measured state (its decision
    is never applied): ``shadow_decision`` holds its answers (the MPC's labels of the states an
    ANN visits, for DAgger) and ``agree`` where both decisions match (ANN vs MPC agreement).
    on_diverge: ``raise`` a :class:`SimulationError` naming scenario, controller and time, or
    ``record`` the run as diverged (NaN from then on) and carry on with the others.
    record: keep full traces; with False only the final state is kept (benchmarks).
    """
    t_s = 1.0 / float(model["fs_hz"])
    batch = len(scenarios)
    true_p, model_p = plant_batch(scenarios, model)
    check_resolvable(true_p, t_s)
    n_each = np.array([sc.n_steps(t_s) for sc in scenarios])
    n = int(n_each.max())

    vref = np.array([sc.vref_v.value[0] for sc in scenarios], dtype=np.float64)
    load = np.array([sc.load_ohm.value[0] for sc in scenarios], dtype=np.float64)
    vin = np.array([sc.vin_v.value[0] for sc in scenarios], dtype=np.float64)
    g = _conductance(load)
    vc = np.array([sc.initial.get("vc_v", sc.vin_v.value[0]) for sc in scenarios], dtype=np.float64)
    il = np.array([sc.initial.get("il_a", 0.0) for sc in scenarios], dtype=np.float64)
    sig_v = np.array([sc.noise.get("vc_v", 0.0) for sc in scenarios])
    sig_i = np.array([sc.noise.get("il_a", 0.0) for sc in scenarios])
    noisy = bool(np.any(sig_v > 0) or np.any(sig_i > 0))
    delayed = np.array([sc.delay_periods > 0 for sc in scenarios])
    any_delay = bool(delayed.any())
    rng = np.random.default_rng(seed)

    true_maps = ModeMaps.build(true_p, g, t_s)
    ctx = ControlContext.at(model_p, g, vin, t_s)
    controller.reset(ctx)
    if shadow is not None:
        shadow.reset(ctx)
    step = step_pwm if controller.pwm else step_switch
    changes = _schedule(scenarios, t_s)

    rows = n + 1 if record else 1
    names = ("vref_v", "vc_v", "il_a", "s", "decision", "load_ohm", "vin_v", "vc_meas_v", "il_meas_a")
    tr = {k: np.full((rows, batch), np.nan) for k in names}
    agree = np.zeros((rows, batch), dtype=bool) if shadow is not None else None
    shadow_d = np.full((rows, batch), np.nan) if shadow is not None else None
    diverged = np.zeros(batch, dtype=bool)
    diverged_at = np.full(batch, np.nan)
    pending = np.zeros(batch)  # decision waiting one period (computation delay)

    bar = tqdm(
        total=n,
        disable=not progress,
        desc=f"simulate {controller.name}",
        unit="period",
        mininterval=0.5,
        leave=False,
    )
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n + 1):
            if k in changes:
                touched = []
                for signal, idx, vals in changes[k]:
                    if signal == "vref_v":
                        vref[idx] = vals
                    elif signal == "vin_v":
                        vin[idx] = vals
                    else:
                        load[idx] = vals
                        g[idx] = _conductance(vals)
                        touched.append(idx)
                if touched:
                    idx = np.unique(np.concatenate(touched))
                    true_maps.update(idx, true_p, g, t_s)
                    ctx.maps.update(idx, model_p, g, t_s)
            if noisy:
                vm = vc + sig_v * rng.standard_normal(batch)
                im = il + sig_i * rng.standard_normal(batch)
            else:
                vm, im = vc, il
            d = controller.decide(vm, im, vref, ctx)
            u = np.where(delayed, pending, d) if any_delay else d
            r = k if record else 0
            if record or k == n:
                tr["vref_v"][r], tr["vc_v"][r], tr["il_a"][r] = vref, vc, il
                tr["s"][r], tr["decision"][r], tr["load_ohm"][r], tr["vin_v"][r] = u, d, load, vin
                tr["vc_meas_v"][r], tr["il_meas_a"][r] = vm, im
            if shadow is not None:
                shadow_d[r] = shadow.decide(vm, im, vref, ctx)
                agree[r] = shadow_d[r] == d
            if k == n:
                break
            if any_delay:
                pending = d
            il, vc = step(il, vc, u, vin, true_maps, true_p, g, t_s)
            bad = ~(np.abs(vc) <= diverge_v) | ~(np.abs(il) <= 100 * diverge_v)
            if bad.any():
                new = bad & ~diverged
                if on_diverge == "raise":
                    b = int(np.flatnonzero(new)[0])
                    raise SimulationError(
                        f"scenario {scenarios[b].name}, controller {controller.name}: state left "
                        f"the valid range at t={(k + 1) * t_s:.6f} s (vc={vc[b]:.4g} V, il={il[b]:.4g} A)"
                    )
                diverged_at[new] = (k + 1) * t_s
                diverged |= bad
                # Park diverged scenarios at a harmless state; their traces are NaN from here on.
                vc = np.where(diverged, vin, vc)
                il = np.where(diverged, 0.0, il)
            if k % 1000 == 999:
                bar.update(1000)
    bar.update(n - bar.n)
    bar.close()

    if record:
        t = np.arange(n + 1) * t_s
        for k_name in names:
            arr = tr[k_name]
            for b in np.flatnonzero(diverged):
                kd = int(round(diverged_at[b] / t_s))
                arr[kd:, b] = np.nan
            for b in range(batch):
                arr[n_each[b] + 1 :, b] = np.nan
    else:
        t = np.array([n * t_s])
    return RunResult(
        scenarios=scenarios,
        controller=controller.name,
        t_s=t,
        n_steps=n_each,
        diverged=diverged,
        diverged_at_s=diverged_at,
        agree=agree,
        shadow_decision=shadow_d,
        final={"vc_v": vc, "il_a": il},
        **tr,
    )
