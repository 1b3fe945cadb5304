"""Closed-loop simulation of a batch of scenarios with one controller, vectorised over scenarios.

Every scenario of the batch advances in lock-step, one switching period per loop iteration; the
loop body is a fixed number of numpy operations on arrays of shape (B,), so the cost per
scenario-period falls as B grows. Scenario inputs (reference, load, input voltage) change only
at event steps, where the affected scenarios' one-period mode maps are recomputed.

One loop (:func:`run_periods`) with parts, each with one interface: the :class:`Plant` (every
row's state, its true parameters, load and EMF, ``advance`` one period), the controllers' view
(:class:`Sensors`, a ControlContext with their own model, load and input voltage), the
:class:`Actuator` (a computation delay), the load and source parts, the traces and the
:class:`Watchdog` (the divergence rule). :func:`simulate` runs one controller on independent
scenarios (:class:`_Batch`); ``boostnet.dcbus.simulate_bus`` runs two converters per bus as
coupled rows of the same loop.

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


#: The divergence rule's current limit, in amperes per volt of ``diverge_v``.
DIVERGE_A_PER_V = 100


def out_of_range(vc_v: np.ndarray, il_a: np.ndarray, diverge_v: float) -> np.ndarray:
    """The divergence rule of every simulator: |v| past ``diverge_v``, |i| past DIVERGE_A_PER_V x
    that (in amperes), or either not a number. Per row."""
    return ~(np.abs(vc_v) <= diverge_v) | ~(np.abs(il_a) <= DIVERGE_A_PER_V * diverge_v)


def any_out_of_range(vc_v: np.ndarray, il_a: np.ndarray, diverge_v: float) -> bool:
    """``out_of_range(...).any()`` by one reduction per array: the watchdog's common case (nothing
    out of range) in 0.7x the element-wise rule's time at B = 1 (timeit). A NaN makes the maximum
    NaN and the comparison False."""
    top = np.maximum.reduce
    return not (
        top(np.abs(vc_v), initial=0.0) <= diverge_v
        and top(np.abs(il_a), initial=0.0) <= DIVERGE_A_PER_V * diverge_v
    )


def _conductance(ohm: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.where(np.isinf(ohm), 0.0, 1.0 / ohm)


def _first(steps, batch_default: float = 0.0) -> float:
    return batch_default if steps is None else steps.value[0]


class IPLoad:
    """The load part of each row beside its resistor: a constant current ``i_a`` and a constant
    power ``p_w`` (the scenario's ``load_a``, ``load_w``), and their undervoltage cut-out: below
    ``load_cutout_v`` they cut out (recorded: when first, how often) until their next scheduled
    step re-arms them. The single-converter batch and the bus share it."""

    def __init__(self, scenarios: list[Scenario], t_s: float):
        b = len(scenarios)
        self.t_s = t_s
        self.i_a = np.array([_first(sc.load_a) for sc in scenarios])
        self.p_w = np.array([_first(sc.load_w) for sc in scenarios])
        self.cutout = np.array([sc.load_cutout_v or 0.0 for sc in scenarios])
        self.cut = np.zeros(b, dtype=bool)
        self.cut_at = np.full(b, np.nan)
        self.cuts = np.zeros(b, dtype=np.int64)

    def event(self, signal: str, idx, vals) -> bool:
        """A scheduled step of ``load_a`` or ``load_w`` (it re-arms the cut-out); False for others."""
        if signal == "load_a":
            self.i_a[idx] = vals
        elif signal == "load_w":
            self.p_w[idx] = vals
        else:
            return False
        self.cut[idx] = False
        return True

    def drawn(self, rows=slice(None)) -> np.ndarray:
        return (self.i_a[rows] > 0) | (self.p_w[rows] > 0)

    def cut_out(self, rows, k: int) -> None:
        """Rows ``rows`` (indices) cut out at step ``k``."""
        self.cut[rows] = True
        self.cuts[rows] += 1
        first = rows[np.isnan(self.cut_at[rows])]
        self.cut_at[first] = k * self.t_s

    def drawing(self, rows=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(I, P) of ``rows`` as drawn now: zero where cut out."""
        on = ~self.cut[rows]
        return np.where(on, self.i_a[rows], 0.0), np.where(on, self.p_w[rows], 0.0)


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
        self.ip = IPLoad(scenarios, t_s)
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
        if self.ip.event(signal, idx, vals):
            return
        if signal == "irradiance":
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
            ip = self.ip
            new = ip.drawn(z) & ~ip.cut[z] & (v < ip.cutout[z])
            if new.any():
                ip.cut_out(z[new], k)
            on = ~ip.cut[z]
            i_a, p_w = ip.drawing(z)
            g_true[z], self.j[z] = zip_tangent(np.where(on, v, 1.0), g[z], i_a, p_w)
            # The controllers see the load as the conductance of the current they measure.
            vmz = np.maximum(vm[z], np.where(on, ip.cutout[z], 1.0))
            g_ctx = g[z] + (i_a + p_w / vmz) / vmz
        return g_ctx

    def load_now(self, vc, g, load) -> np.ndarray:
        """The load as the resistance it presents at ``vc`` (traces' load_ohm), per row."""
        out = load.copy()
        z = self.zip
        if z.size:
            on = ~self.ip.cut[z]
            v = np.maximum(vc[z], 1e-9)
            gz = g[z] + np.where(on, (self.ip.i_a[z] + self.ip.p_w[z] / v) / v, 0.0)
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


class Plant:
    """The plant part of a batch: every row's state (``vc``, ``il``) and what drives it, its true
    parameters ``p``, the load conductance ``g`` and current sink ``j`` it sees, the input EMF
    ``vin``, and its one-period mode maps. Load and source parts write ``g``, ``j``, ``vin`` and
    ``p`` and call :meth:`refresh` for the rows they changed; :meth:`advance` steps every row."""

    def __init__(self, vc, il, vin, g, p: PlantParams, t_s: float, *, pwm: bool, j=None):
        self.vc, self.il, self.vin, self.g, self.p, self.t_s, self.j = vc, il, vin, g, p, t_s, j
        self.maps = ModeMaps.build(p, g, t_s, sink=j is not None)
        self._step = step_pwm if pwm else step_switch

    def refresh(self, idx) -> None:
        self.maps.update(idx, self.p, self.g, self.t_s)

    def advance(self, u) -> None:
        self.il, self.vc = self._step(
            self.il, self.vc, u, self.vin, self.maps, self.p, self.g, self.t_s, self.j
        )

    def park(self, rows) -> None:
        """Diverged rows to a harmless state (their traces are NaN from then on)."""
        self.vc = np.where(rows, self.vin, self.vc)
        self.il = np.where(rows, 0.0, self.il)


class Sensors:
    """What the controllers measure of the plant's state: the scenarios' Gaussian sensor noise
    (one draw for v, then one for i, per period) or the state itself."""

    def __init__(self, scenarios: list[Scenario], seed: int):
        self.sig_v = np.array([sc.noise.get("vc_v", 0.0) for sc in scenarios])
        self.sig_i = np.array([sc.noise.get("il_a", 0.0) for sc in scenarios])
        self.noisy = bool(np.any(self.sig_v > 0) or np.any(self.sig_i > 0))
        self.rng = np.random.default_rng(seed)

    def measure(self, vc, il) -> tuple[np.ndarray, np.ndarray]:
        if not self.noisy:
            return vc, il
        b = vc.shape[0]
        return vc + self.sig_v * self.rng.standard_normal(b), il + self.sig_i * self.rng.standard_normal(b)


class Actuator:
    """The switch: a scenario's decision applied in the same period, or one period late (its
    ``delay_periods``: a computation delay)."""

    def __init__(self, scenarios: list[Scenario]):
        self.delayed = np.array([sc.delay_periods > 0 for sc in scenarios])
        self.any = bool(self.delayed.any())
        self.pending = np.zeros(len(scenarios))

    def apply(self, d):
        if not self.any:
            return d
        u = np.where(self.delayed, self.pending, d)
        self.pending = d
        return u


class Watchdog:
    """The divergence rule (:func:`out_of_range`) per unit of the batch (a scenario; a bus's two
    rows): ``raise`` a SimulationError worded by ``describe(unit, t)``, or ``record`` the unit as
    diverged and park its rows."""

    def __init__(self, units: int, diverge_v: float, on_diverge: str, describe, unit_of=None, rows_of=None):
        self.diverged = np.zeros(units, dtype=bool)
        self.at_s = np.full(units, np.nan)
        self.diverge_v, self.on_diverge, self.describe = diverge_v, on_diverge, describe
        self.unit_of = unit_of  # rows -> units (None: one row per unit)
        self.rows_of = rows_of  # units -> rows

    def check(self, k: int, plant: Plant) -> None:
        if not any_out_of_range(plant.vc, plant.il, self.diverge_v):
            return
        bad = out_of_range(plant.vc, plant.il, self.diverge_v)
        if self.unit_of is not None:
            bad = self.unit_of(bad)
        new = bad & ~self.diverged
        t = (k + 1) * plant.t_s
        if new.any() and self.on_diverge == "raise":
            raise SimulationError(self.describe(int(np.flatnonzero(new)[0]), t, plant))
        self.at_s[new] = t
        self.diverged |= bad
        plant.park(self.diverged if self.rows_of is None else self.rows_of(self.diverged))


def end_traces(arrays, n_each, watchdog: Watchdog, t_s: float) -> None:
    """NaN in every trace (batch on the last axis) after its unit's end and after its divergence."""
    for b in range(len(n_each)):
        end = int(n_each[b]) + 1
        if watchdog.diverged[b]:
            end = min(end, int(round(watchdog.at_s[b] / t_s)))
        for arr in arrays:
            arr[end:, ..., b] = np.nan


def run_periods(n: int, system, watchdog: Watchdog, bar=None) -> None:
    """The simulation loop, one switching period per iteration: the inputs of period k (scheduled
    events, then the load and source parts), the controllers' decision at sample k (recorded with
    the state), then the plant's step and the divergence rule. ``system`` provides ``inputs(k)``,
    ``control(k)`` (the applied switch states or duties) and ``plant``."""
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n + 1):
            system.inputs(k)
            u = system.control(k)
            if k == n:
                break
            system.plant.advance(u)
            watchdog.check(k, system.plant)
            if bar is not None and k % 1000 == 999:
                bar.update(1000)


TRACES = ("vref_v", "vc_v", "il_a", "s", "decision", "load_ohm", "vin_v", "vc_meas_v", "il_meas_a")


class _Batch:
    """One controller (and an optional shadow) on B independent scenarios: the parts of the loop.

    Parts: the scheduled inputs (reference, resistive load and input EMF, per scenario), the
    microgrid rows' load and source part (:class:`_Microgrid`), the :class:`Plant`, the
    controllers' view (:class:`Sensors`, a ControlContext with their own model, load and input
    voltage), the :class:`Actuator` and the traces. An update names the part it reaches."""

    def __init__(self, scenarios, controller, model, shadow, seed, record):
        t_s = 1.0 / float(model["fs_hz"])
        true_p, model_p = plant_batch(scenarios, model)
        check_resolvable(true_p, t_s)
        self.t_s, self.n_each = t_s, np.array([sc.n_steps(t_s) for sc in scenarios])
        self.n = n = int(self.n_each.max())
        self.vref = np.array([sc.vref_v.value[0] for sc in scenarios], dtype=np.float64)
        self.load = np.array([sc.load_ohm.value[0] for sc in scenarios], dtype=np.float64)
        vin = np.array([sc.vin_v.value[0] for sc in scenarios], dtype=np.float64)
        self.g = _conductance(self.load)  # the resistive part of each load
        vc = np.array([sc.initial.get("vc_v", sc.vin_v.value[0]) for sc in scenarios], dtype=np.float64)
        il = np.array([sc.initial.get("il_a", 0.0) for sc in scenarios], dtype=np.float64)
        mg_rows = _microgrid_rows(scenarios)
        self.mg = mg = _Microgrid(scenarios, true_p, t_s, n, mg_rows)
        sink = mg.j if mg.active else None
        self.plant = Plant(
            vc, il, vin, self.g.copy(), mg.p if mg.active else true_p, t_s, pwm=controller.pwm, j=sink
        )
        self.ctx = ControlContext.at(model_p, self.g.copy(), vin.copy(), t_s)
        self.sensors, self.actuator = Sensors(scenarios, seed), Actuator(scenarios)
        self.controller, self.shadow, self.record = controller, shadow, record
        controller.reset(self.ctx)
        if shadow is not None:
            shadow.reset(self.ctx)
        self.changes = event_schedule(scenarios, t_s, mg_rows)
        rows, batch = (n + 1 if record else 1), len(scenarios)
        self.tr = {k: np.full((rows, batch), np.nan) for k in TRACES}
        self.agree = np.zeros((rows, batch), dtype=bool) if shadow is not None else None
        self.shadow_d = np.full((rows, batch), np.nan) if shadow is not None else None

    def _event(self, signal, idx, vals, touched) -> None:
        if signal == "vref_v":
            self.vref[idx] = vals
        elif signal == "vin_v":  # the EMF, and the input voltage the controllers measure
            self.plant.vin[idx] = vals
            self.ctx.vin_v[idx] = vals
        elif signal == "load_ohm":  # the resistive part, as the plant and the controllers see it
            self.load[idx] = vals
            self.g[idx] = _conductance(vals)
            self.plant.g[idx] = self.g[idx]
            self.ctx.g_s[idx] = self.g[idx]
            touched.append(idx)
        else:
            self.mg.event(signal, idx, vals)

    def inputs(self, k: int) -> None:
        if k in self.changes:
            touched: list = []
            for signal, idx, vals in self.changes[k]:
                self._event(signal, idx, vals, touched)
            if touched:
                idx = np.unique(np.concatenate(touched))
                self.plant.refresh(idx)
                self.ctx.maps.update(idx, self.ctx.model, self.ctx.g_s, self.t_s)
        self.vm, self.im = self.sensors.measure(self.plant.vc, self.plant.il)
        if self.mg.active:
            self._microgrid(k)

    def _microgrid(self, k: int) -> None:
        """The dynamic rows' load and source part: the plant's EMF, conductance and sink, and
        the controllers' view of the load and of the input at its terminals."""
        mg, plant, ctx = self.mg, self.plant, self.ctx
        gz = mg.period(k, plant.vc, plant.il, plant.vin, self.g, plant.g, self.vm)
        if mg.dyn.size:
            plant.refresh(mg.dyn)
        if gz is not None:
            ctx.g_s[mg.zip] = gz
            ctx.maps.update(mg.zip, ctx.model, ctx.g_s, self.t_s)
        if mg.ramp.size:  # a ramped EMF, measured as it is (then at the terminals, below)
            ctx.vin_v[mg.ramp] = plant.vin[mg.ramp]
        if mg.src.size:
            ctx.vin_v[mg.src] = plant.vin[mg.src] - mg.r_series[mg.src] * self.im[mg.src]

    def control(self, k: int):
        vm, im, plant = self.vm, self.im, self.plant
        d = self.controller.decide(vm, im, self.vref, self.ctx)
        u = self.actuator.apply(d)
        r = k if self.record else 0
        if self.record or k == self.n:
            tr = self.tr
            tr["vref_v"][r], tr["vc_v"][r], tr["il_a"][r] = self.vref, plant.vc, plant.il
            tr["s"][r], tr["decision"][r] = u, d
            if self.mg.active:  # the load as it is, and the input at its terminals
                tr["load_ohm"][r] = self.mg.load_now(plant.vc, self.g, self.load)
                tr["vin_v"][r] = plant.vin - self.mg.r_series * plant.il
            else:
                tr["load_ohm"][r], tr["vin_v"][r] = self.load, plant.vin
            tr["vc_meas_v"][r], tr["il_meas_a"][r] = vm, im
        if self.shadow is not None:
            self.shadow_d[r] = self.shadow.decide(vm, im, self.vref, self.ctx)
            self.agree[r] = self.shadow_d[r] == d
        return u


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
    system = _Batch(scenarios, controller, model, shadow, seed, record)
    n, t_s = system.n, system.t_s

    def describe(b, t, plant):
        return (
            f"scenario {scenarios[b].name}, controller {controller.name}: state left the valid range at "
            f"t={t:.6f} s (vc={plant.vc[b]:.4g} V, il={plant.il[b]:.4g} A)"
        )

    watchdog = Watchdog(len(scenarios), diverge_v, on_diverge, describe)
    bar = tqdm(
        total=n,
        disable=not progress,
        desc=f"simulate {controller.name}",
        unit="period",
        mininterval=0.5,
        leave=False,
    )
    run_periods(n, system, watchdog, bar)
    bar.update(n - bar.n)
    bar.close()
    tr, mg = system.tr, system.mg
    if record:
        t = np.arange(n + 1) * t_s
        end_traces(tr.values(), system.n_each, watchdog, t_s)
    else:
        t = np.array([n * t_s])
    return RunResult(
        scenarios=scenarios,
        controller=controller.name,
        t_s=t,
        n_steps=system.n_each,
        diverged=watchdog.diverged,
        diverged_at_s=watchdog.at_s,
        agree=system.agree,
        shadow_decision=system.shadow_d,
        final={"vc_v": system.plant.vc, "il_a": system.plant.il},
        load_cut_at_s=mg.ip.cut_at if mg.active else None,
        load_cuts=mg.ip.cuts if mg.active else None,
        **tr,
    )
