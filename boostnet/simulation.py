"""Closed-loop simulation of a batch of scenarios with one controller, vectorised over scenarios.

Every scenario of the batch advances in lock-step, one switching period per loop iteration; the
loop body is a fixed number of numpy operations on arrays of shape (B,), so the cost per
scenario-period falls as B grows. Scenario inputs (reference, load, input voltage) change only
at event steps, where the affected scenarios' one-period mode maps are recomputed.

DC-microgrid scenarios (a constant-current or constant-power load part, or a PV source) are the
batch's *dynamic* rows: their maps are rebuilt every period, the load linearised at the period's
starting voltage (:func:`boostnet.plant.zip_tangent`) and a PV curve replaced by the Thevenin
equivalent of the segment the inductor current is on. A batch without them runs the code of a
resistor-only batch, operation for operation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .controllers.base import ControlContext, Controller
from .errors import SimulationError
from .plant import ModeMaps, PlantParams, check_resolvable, step_pwm, step_switch, zip_tangent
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
    #: Per scenario: when its load's I/P part first cut out (undervoltage; NaN: never), and how often.
    load_cut_at_s: np.ndarray | None = None
    load_cuts: np.ndarray | None = None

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


def _microgrid_rows(scenarios: list[Scenario]) -> list[int]:
    """The scenarios with a microgrid key (an I/P load part or a source), in one cheap pass."""
    return [
        b
        for b, sc in enumerate(scenarios)
        if sc.load_a is not None or sc.load_w is not None or sc.source is not None
    ]


def _signal(sc: Scenario, signal: str):
    if signal == "irradiance":
        return sc.source.irradiance if sc.source is not None else None
    if signal == "vin_v" and sc.source is not None and sc.source.vin_ramp:
        return None  # ramped: set every period, not stepped
    return getattr(sc, signal)


def event_schedule(scenarios: list[Scenario], t_s: float, mg_rows: list[int] | None = None):
    """Per-step changes: {k: [(signal, scenario index array, values array)]}.

    ``mg_rows``: the scenarios with microgrid keys (:func:`_microgrid_rows`); only they are looked
    at for the microgrid signals, so a resistor-only batch costs what it did."""
    changes: dict[int, list] = {}
    mg = set(_microgrid_rows(scenarios) if mg_rows is None else mg_rows)
    for signal in ("vref_v", "load_ohm", "vin_v", "load_a", "load_w", "irradiance"):
        per_k: dict[int, tuple[list, list]] = {}
        base = signal in ("vref_v", "load_ohm", "vin_v")
        rows = enumerate(scenarios) if base else ((b, scenarios[b]) for b in sorted(mg))
        for b, sc in rows:
            steps = _signal(sc, signal) if b in mg else getattr(sc, signal)
            if steps is None:
                continue
            for t, val in zip(steps.time_s[1:], steps.value[1:]):
                k = int(round(t / t_s))
                per_k.setdefault(k, ([], []))
                per_k[k][0].append(b)
                per_k[k][1].append(val)
        for k, (idx, vals) in per_k.items():
            changes.setdefault(k, []).append((signal, np.array(idx), np.array(vals, dtype=np.float64)))
    return changes


def out_of_range(vc_v: np.ndarray, il_a: np.ndarray, diverge_v: float) -> np.ndarray:
    """The divergence rule of every simulator: |v| past ``diverge_v``, |i| past 100 x that (in
    amperes), or either not a number. Per row."""
    return ~(np.abs(vc_v) <= diverge_v) | ~(np.abs(il_a) <= 100 * diverge_v)


def _conductance(ohm: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.where(np.isinf(ohm), 0.0, 1.0 / ohm)


def _first(steps, batch_default: float = 0.0) -> float:
    return batch_default if steps is None else steps.value[0]


class _Microgrid:
    """The dynamic rows of a batch (ZIP loads, PV sources, ramped or resistive sources): their
    per-period linearisation, cut-outs and what the controllers measure of them."""

    def __init__(self, scenarios: list[Scenario], true_p: PlantParams, t_s: float, n: int, rows: list[int]):
        """``rows``: :func:`_microgrid_rows` of the batch (none: inactive, nothing else is set)."""
        b = len(scenarios)
        self.active = False
        if not rows:
            return
        self.zip = np.array([r for r in rows if scenarios[r].zip_load], dtype=np.int64)
        self.pv = np.array([r for r in rows if scenarios[r].pv], dtype=np.int64)
        self.dyn = np.union1d(self.zip, self.pv)
        self.r_src = np.zeros(b)
        for r in rows:
            if scenarios[r].source is not None:
                self.r_src[r] = scenarios[r].source.r_ohm
        self.ramp = np.array(
            [r for r in rows if scenarios[r].source and scenarios[r].source.vin_ramp], dtype=np.int64
        )
        #: rows whose input terminal voltage differs from the EMF (a resistance or a PV curve)
        self.src = np.union1d(np.flatnonzero(self.r_src > 0), self.pv)
        self.active = bool(self.dyn.size or self.src.size or self.ramp.size)
        if not self.active:
            return
        self.t_s = t_s
        self.rl_base = true_p.rl_ohm + self.r_src  # a series source resistance adds to the inductor's
        self.p = PlantParams(true_p.l_h, true_p.c_f, self.rl_base.copy())
        self.r_series = self.r_src.copy()  # source resistance seen at the terminals (+ the PV segment's)
        self.i_a = np.array([_first(sc.load_a) for sc in scenarios])
        self.p_w = np.array([_first(sc.load_w) for sc in scenarios])
        self.cutout = np.array([sc.load_cutout_v or 0.0 for sc in scenarios])
        self.cut = np.zeros(b, dtype=bool)
        self.cut_at = np.full(b, np.nan)
        self.cuts = np.zeros(b, dtype=np.int64)
        self.j = np.zeros(b) if self.zip.size else None
        # PV curves padded to one length with flat segments past the last point (the voltage stays
        # at the last point's beyond it, as a bypass diode clamps): E_k, R_k and the breakpoints.
        if self.pv.size:
            m = 1 + max(len(scenarios[r].source.pv_iv) for r in self.pv)
            cur = np.zeros((self.pv.size, m))
            vol = np.zeros((self.pv.size, m))
            for q, r in enumerate(self.pv):
                pts = np.array(scenarios[r].source.pv_iv)
                extra = np.arange(1, m - len(pts) + 1, dtype=np.float64)
                cur[q] = np.r_[pts[:, 0], pts[-1, 0] + extra]
                vol[q] = np.r_[pts[:, 1], np.full(extra.size, pts[-1, 1])]
            self.pv_r = (vol[:, :-1] - vol[:, 1:]) / (cur[:, 1:] - cur[:, :-1])  # >= 0 per segment
            self.pv_e = vol[:, :-1] + self.pv_r * cur[:, :-1]  # open-circuit intercept of each
            self.pv_i = cur[:, 1:-1]  # inner breakpoints (at irradiance 1)
            self.irr = np.array([_first(scenarios[r].source.irradiance, 1.0) for r in self.pv])
        if self.ramp.size:
            mid = (np.arange(n) + 0.5) * t_s  # a ramp's value at the period's midpoint
            self.vin_ramp = np.stack(
                [np.interp(mid, scenarios[r].vin_v.time_s, scenarios[r].vin_v.value) for r in self.ramp]
            )

    def event(self, signal: str, idx, vals) -> None:
        if signal == "load_a":
            self.i_a[idx] = vals
            self.cut[idx] = False  # a scheduled step re-arms the cut-out
        elif signal == "load_w":
            self.p_w[idx] = vals
            self.cut[idx] = False
        elif signal == "irradiance":
            self.irr[np.searchsorted(self.pv, idx)] = vals

    def period(self, k: int, vc, il, vin, g, g_true, vm) -> tuple:
        """Before period k: the plant's inputs (EMF in ``vin``, ``g_true``, ``self.j``, ``self.p``)
        and the controllers' view (load conductance at the measured ``vm``) of the dynamic rows."""
        if self.ramp.size:
            vin[self.ramp] = self.vin_ramp[:, min(k, self.vin_ramp.shape[1] - 1)]
        if self.pv.size:
            seg = (il[self.pv, None] >= self.pv_i * self.irr[:, None]).sum(axis=1)
            q = np.arange(self.pv.size)
            r_k = self.pv_r[q, seg] / self.irr
            vin[self.pv] = self.pv_e[q, seg]
            self.r_series[self.pv] = self.r_src[self.pv] + r_k
            self.p.rl_ohm[self.pv] = self.rl_base[self.pv] + r_k
        g_ctx = None
        if self.zip.size:
            z = self.zip
            v = vc[z]
            drawn = (self.i_a[z] > 0) | (self.p_w[z] > 0)
            new = drawn & ~self.cut[z] & (v < self.cutout[z])
            if new.any():
                rows = z[new]
                self.cut[rows] = True
                self.cuts[rows] += 1
                first = rows[np.isnan(self.cut_at[rows])]
                self.cut_at[first] = k * self.t_s
            on = ~self.cut[z]
            i_a, p_w = np.where(on, self.i_a[z], 0.0), np.where(on, self.p_w[z], 0.0)
            g_true[z], self.j[z] = zip_tangent(np.where(on, v, 1.0), g[z], i_a, p_w)
            # The controllers see the load as the conductance of the current they measure.
            vmz = np.maximum(vm[z], np.where(on, self.cutout[z], 1.0))
            g_ctx = g[z] + (i_a + p_w / vmz) / vmz
        return g_ctx

    def load_now(self, vc, g, load) -> np.ndarray:
        """The load as the resistance it presents at ``vc`` (traces' load_ohm), per row."""
        out = load.copy()
        z = self.zip
        if z.size:
            on = ~self.cut[z]
            v = np.maximum(vc[z], 1e-9)
            gz = g[z] + np.where(on, (self.i_a[z] + self.p_w[z] / v) / v, 0.0)
            with np.errstate(divide="ignore"):
                out[z] = np.where(gz > 0, 1.0 / gz, np.inf)
        return out


def plant_batch(scenarios: list[Scenario], model: dict) -> tuple[PlantParams, PlantParams]:
    """(true, model) parameters per scenario: the scenario's ``plant:`` overrides the model's
    (absolute values, or ``*_scale`` factors of the model's)."""
    b = len(scenarios)
    keys = ("l_h", "c_f", "rl_ohm")
    plants = [sc.true_plant(model) for sc in scenarios]
    true = {k: np.array([p[k] for p in plants], dtype=np.float64) for k in keys}
    return PlantParams(**true), PlantParams.broadcast(b, *(model[k] for k in keys))


def simulate(  # noqa: C901 (tools/complexity.txt)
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

    mg_rows = _microgrid_rows(scenarios)
    mg = _Microgrid(scenarios, true_p, t_s, n, mg_rows)
    if mg.active:
        true_p = mg.p
        g_true = g.copy() if mg.zip.size else g
        g_ctx = g.copy() if mg.zip.size else g
        vin_ctx = vin.copy() if mg.src.size else vin
    else:
        g_true, g_ctx, vin_ctx = g, g, vin
    true_maps = ModeMaps.build(true_p, g_true, t_s, sink=mg.active and mg.j is not None)
    ctx = ControlContext.at(model_p, g_ctx, vin_ctx, t_s)
    controller.reset(ctx)
    if shadow is not None:
        shadow.reset(ctx)
    step = step_pwm if controller.pwm else step_switch
    changes = event_schedule(scenarios, t_s, mg_rows)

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
                        if vin_ctx is not vin:
                            vin_ctx[idx] = vals
                    elif signal == "load_ohm":
                        load[idx] = vals
                        g[idx] = _conductance(vals)
                        if g_true is not g:
                            g_true[idx] = g[idx]
                            g_ctx[idx] = g[idx]
                        touched.append(idx)
                    else:
                        mg.event(signal, idx, vals)
                if touched:
                    idx = np.unique(np.concatenate(touched))
                    true_maps.update(idx, true_p, g_true, t_s)
                    ctx.maps.update(idx, model_p, g_ctx, t_s)
            if noisy:
                vm = vc + sig_v * rng.standard_normal(batch)
                im = il + sig_i * rng.standard_normal(batch)
            else:
                vm, im = vc, il
            if mg.active:
                gz = mg.period(k, vc, il, vin, g, g_true, vm)
                if mg.dyn.size:
                    true_maps.update(mg.dyn, true_p, g_true, t_s)
                if gz is not None:
                    g_ctx[mg.zip] = gz
                    ctx.maps.update(mg.zip, model_p, g_ctx, t_s)
                if mg.src.size:  # (without such rows vin_ctx is vin itself)
                    vin_ctx[mg.src] = vin[mg.src] - mg.r_series[mg.src] * im[mg.src]
            d = controller.decide(vm, im, vref, ctx)
            u = np.where(delayed, pending, d) if any_delay else d
            r = k if record else 0
            if record or k == n:
                tr["vref_v"][r], tr["vc_v"][r], tr["il_a"][r] = vref, vc, il
                tr["s"][r], tr["decision"][r], tr["load_ohm"][r], tr["vin_v"][r] = u, d, load, vin
                if mg.active:  # the load as it is, and the input at its terminals
                    tr["load_ohm"][r] = mg.load_now(vc, g, load)
                    tr["vin_v"][r] = vin - mg.r_series * il
                tr["vc_meas_v"][r], tr["il_meas_a"][r] = vm, im
            if shadow is not None:
                shadow_d[r] = shadow.decide(vm, im, vref, ctx)
                agree[r] = shadow_d[r] == d
            if k == n:
                break
            if any_delay:
                pending = d
            if mg.active:
                il, vc = step(il, vc, u, vin, true_maps, true_p, g_true, t_s, mg.j)
            else:
                il, vc = step(il, vc, u, vin, true_maps, true_p, g, t_s)
            bad = out_of_range(vc, il, diverge_v)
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
        load_cut_at_s=mg.cut_at if mg.active else None,
        load_cuts=mg.cuts if mg.active else None,
        **tr,
    )
