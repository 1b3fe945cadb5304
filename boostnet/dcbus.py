"""Two boost converters on one DC bus: cables, droop, a shared ZIP load (issue 20, item 4).

Each converter k = 1, 2 has its own L, C, rL and controller and feeds, through a cable of
resistance ``r_k``, one bus node that supplies the shared load ``v_b/R + I + P/v_b`` (a scenario's
``load_ohm``, ``load_a``, ``load_w``). Its reference is drooped by its measured output current:
``vref_k = vref - droop_k io_k``. The two converters are two rows of the plant's batch (B bus
scenarios are 2B rows, converter-major: row ``k B + b``), stepped by the plant's own exact flows.

Physics
-------
The bus node has no capacitor, so its voltage is algebraic: ``sum_k (v_k - v_b)/r_k = v_b/R + I +
P/v_b``. With ``G = sum 1/r_k``, ``S = sum v_k/r_k``, ``A = G + 1/R`` and ``c = S - I`` that is
``A v_b^2 - c v_b + P = 0``; for P > 0 the bus takes the higher root (the stable one: the node's
incremental conductance ``D = A - P/v_b^2 = sqrt(c^2 - 4AP)/v_b`` is >= 0 there), for P = 0
``v_b = c/A``. Where the quadratic has no real root (the converters cannot deliver P through their
cables), or the root lies below ``load_cutout_v``, the I and P parts cut out, as a scenario's do
(recorded: when first, how often, and how often for want of a root), until their next step.

Per switching period, converter k's output current ``io_k(v_1, v_2) = (v_k - v_b)/r_k`` is
linearised about the period start in its own voltage with the other converter's held: its
capacitor sees the conductance ``g_k = d io_k/d v_k = (1 - 1/(r_k D))/r_k`` and the sink
``j_k = io_k0 - g_k v_k0``, and each row is stepped with ``ModeMaps.build(p, g, t_s, sink=True)`` /
``step_switch(..., j)`` (``step_pwm`` for PWM controllers), exactly as ``simulation._Microgrid``
steps a ZIP load.

Splitting error. Inside a period capacitor k sees ``g_k v_k + j_k`` instead of the true cable
current; the difference is ``eps_k = c_ko (v_o(t) - v_o0)`` with ``c_ko = d io_k/d v_o =
-1/(r_k r_o D)`` (the other converter's voltage held at its start value; for a resistor load that
is all, the cable currents being affine in the voltages) plus, with a CPL, a term second order in
the change of v_b (the node's P/v_b). To first order the local error is ``dv_k = int eps_k dt / C_k``
(and ``di_k = -int (1-u_k) dv_k(t) dt / L_k``): the capacitor sees the other converter about half a
period late. With ``D >= G`` (a passive load, 1/R >= P/v_b^2) ``|c_ko| T / C_k <= kappa_k``, the
coupling number ``kappa_k = T/(C_k (r_1 + r_2))``, so ``|dv_k| <= kappa_k |mean over the period of
(v_o(t) - v_o0)|``: O(T^2) per period, O(T) globally (a first-order splitting; halving T halves
the error). Bounds: in the energy norm ``W = sqrt(sum_k L_k di_k^2 + C_k dv_k^2)`` each row's model
is dissipative while ``g_k >= 0``, so a period's local error is at most
``sqrt(T int sum_k eps_k^2/C_k dt)``; the true plant is incrementally passive while 1/R >= P/v_b^2
(the cable network's Jacobian is then positive semi-definite), so the global error at a sample is
at most the sum of the local errors before it. tests/test_bus.py checks all of this against
``solve_ivp`` of the coupled nonlinear 4-state system. :func:`simulate_bus` refuses
``kappa_k > MAX_COUPLING``: there the cables equalise the capacitors within a few periods and the
held voltage is no small error any more. The paper's plant (C = 0.1 F) with 50-100 mOhm cables has
kappa ~ 4e-3 (bus voltage error ~1e-3 V); C = 10 mF, kappa 0.04: ~0.02-0.04 V.

Controllers. Converter k's controller decides from its own measurements (v_k, i_L,k), its drooped
reference and a :class:`~boostnet.controllers.base.ControlContext` of its own rows: its model is its
converter's own L, C, rL (a converter's controller is designed for that converter, so ``l_scale``
etc. are no plant mismatch here), ``g_s`` the measured output conductance ``io_k / v_k`` and
``vin_v`` the input voltage; the maps follow ``g_s`` every period. The same controller object for
both converters decides for all 2B rows at once.

Bus scenario file (``conf/bus/<name>.yaml``)::

    name: bus_share
    description: "..."
    duration_s: 0.8
    vref_v: [[0.0, 95.0]]
    vin_v: [[0.0, 70.0]]
    load_ohm: [[0.0, 20.0], [0.5, 10.0]]         # and/or load_a, load_w with load_cutout_v
    initial: {vc_v: 70.0, il_a: 0.0}             # both converters
    converters:                                  # exactly two
      - {cable_ohm: 0.05, droop_ohm: 0.2}
      - {l_scale: 1.5, c_scale: 0.8, rl_scale: 1.0, cable_ohm: 0.1, droop_ohm: 0.3}

The shared part is parsed by :func:`boostnet.scenario.parse_scenario` (every rule and refusal of a
scenario); ``l_scale``, ``c_scale``, ``rl_scale`` (> 0, default 1) scale the plant preset's
values, ``cable_ohm`` (> 0, required), ``droop_ohm`` (>= 0, default 0). Bad input raises a
one-line :class:`~boostnet.errors.ConfigError`.

The command line (``python -m boostnet.bus``) and the loading of shipped bus files live in
:mod:`boostnet.bus`, above the pipeline; this module is core physics and knows no file paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .constraints import Real
from .controllers.base import ControlContext, Controller
from .errors import ConfigError
from .metrics import run_metrics, segment_bounds
from .plant import PlantParams, check_resolvable
from .scenario import NAME_ALLOWED, NAME_PATTERN, Scenario, parse_scenario
from .simulation import IPLoad, Plant, Watchdog, end_traces, event_schedule, run_periods
from .text import plural

#: The scenario keys a bus file shares (parsed by parse_scenario), besides ``converters``.
SHARED_KEYS = (
    "name",
    "description",
    "duration_s",
    "vref_v",
    "vin_v",
    "load_ohm",
    "load_a",
    "load_w",
    "load_cutout_v",
    "initial",
)
BUS_KEYS = (*SHARED_KEYS, "converters")
CONVERTER_KEYS = ("l_scale", "c_scale", "rl_scale", "cable_ohm", "droop_ohm")
N_CONVERTERS = 2
#: The largest coupling number T / (C_k (r_1 + r_2)) simulated (see the module docstring).
MAX_COUPLING = 0.05
#: Cable and droop resistances: a cable of 0.1 mOhm is a busbar (below, 1/r overflows the bus node's
#: arithmetic: 1e-300 ohm gave NaN); a droop above 100 ohm moves the reference by kilovolts per ampere.
CABLE_OHM = (1e-4, 1e3)
MAX_DROOP_OHM = 100.0
#: A bus file's converter fields and what each may be (boostnet.constraints).
CONVERTER_FIELDS = {
    "cable_ohm": Real(*CABLE_OHM, allowed=f"a cable resistance in [{CABLE_OHM[0]:g}, {CABLE_OHM[1]:g}] ohm"),
    "droop_ohm": Real(0, MAX_DROOP_OHM, allowed=f"a droop resistance in [0, {MAX_DROOP_OHM:g}] ohm"),
    **{
        k: Real(0, None, "neither", allowed="a finite factor > 0 of the plant preset's value")
        for k in ("l_scale", "c_scale", "rl_scale")
    },
}
DEFAULT_CONTROLLERS = ("mpc", "mpc")


@dataclass(frozen=True)
class Converter:
    """One converter of the bus: its plant as factors of the preset's, its cable and its droop."""

    cable_ohm: float
    droop_ohm: float = 0.0
    l_scale: float = 1.0
    c_scale: float = 1.0
    rl_scale: float = 1.0

    def plant(self, model: dict) -> dict:
        """Its ``l_h``, ``c_f``, ``rl_ohm`` on the preset ``model``."""
        return {
            "l_h": float(model["l_h"]) * self.l_scale,
            "c_f": float(model["c_f"]) * self.c_scale,
            "rl_ohm": float(model["rl_ohm"]) * self.rl_scale,
        }

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in CONVERTER_KEYS}


@dataclass(frozen=True)
class BusScenario:
    """A bus scenario: the shared part (a :class:`Scenario`: reference, input, load, start) and
    the two converters."""

    scenario: Scenario
    converters: tuple[Converter, Converter]

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def description(self) -> str:
        return self.scenario.description

    def ideal_share(self) -> float:
        """Converter 1's share of the load current with both holding ``v_k = vref - d_k io_k``:
        ``io_k (r_k + d_k)`` is then equal for both, so ``(r_2 + d_2) / sum_k (r_k + d_k)``."""
        a, b = (c.cable_ohm + c.droop_ohm for c in self.converters)
        return b / (a + b)

    def to_dict(self) -> dict:
        keep = set(SHARED_KEYS) - {"description"}
        out = {k: v for k, v in self.scenario.to_dict().items() if k in keep}
        if self.description:
            out["description"] = self.description
        out["converters"] = [c.to_dict() for c in self.converters]
        return out


# ----------------------------------------------------------------------------------- parsing
def _converter(raw, where: str) -> Converter:
    if not isinstance(raw, dict):
        raise ConfigError(where, raw, f"a mapping with keys from {list(CONVERTER_KEYS)}")
    for key in raw:
        if key not in CONVERTER_KEYS:
            raise ConfigError(f"{where}.{key}", raw[key], f"one of the keys {list(CONVERTER_KEYS)}")
    if "cable_ohm" not in raw:
        raise ConfigError(f"{where}.cable_ohm", "(missing)", CONVERTER_FIELDS["cable_ohm"].allowed)
    out = {k: float(c(f"{where}.{k}", raw[k])) for k, c in CONVERTER_FIELDS.items() if k in raw}
    return Converter(**out)


def parse_bus(raw, default_vin_v: float = 70.0) -> BusScenario:
    """Validate a bus scenario mapping (one clear ConfigError otherwise)."""
    if not isinstance(raw, dict):
        parse_scenario(raw)  # refuses a non-mapping with the scenario's own line
    name = raw.get("name", "unnamed")
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError("bus: name", name, NAME_ALLOWED)
    for key in raw:
        if key not in BUS_KEYS:
            raise ConfigError(f"bus {name}", str(key), f"one of the keys {list(BUS_KEYS)}")
    scenario = parse_scenario(
        {k: v for k, v in raw.items() if k != "converters"}, default_vin_v=default_vin_v
    )
    where = f"bus {name}: converters"
    conv = raw.get("converters")
    shape = f"a list of exactly {N_CONVERTERS} mappings with keys from {list(CONVERTER_KEYS)}"
    if conv is None:
        raise ConfigError(where, "(missing)", shape)
    if not isinstance(conv, list):
        raise ConfigError(where, conv, shape)
    if len(conv) != N_CONVERTERS:
        raise ConfigError(where, f"<{len(conv)} converters>", shape)
    return BusScenario(scenario, tuple(_converter(c, f"{where}[{k}]") for k, c in enumerate(conv)))


# ----------------------------------------------------------------------------------- physics
def bus_voltage(vc, r, gr, i_a, p_w):
    """The bus node's voltage and incremental conductance for converter voltages ``vc`` (2, B),
    cable resistances ``r`` (2, B) and the load ``gr`` (S), ``i_a`` (A), ``p_w`` (W) per bus (B,).

    Returns (v_b, D, disc): the higher root, ``D = A - P/v_b^2`` and the discriminant ``c^2 - 4AP``
    (< 0: no real root; v_b is then the fold's ``c / 2A``)."""
    a = 1.0 / r[0] + 1.0 / r[1] + gr
    c = vc[0] / r[0] + vc[1] / r[1] - i_a
    disc = c * c - 4.0 * a * p_w
    cpl = p_w > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        vb = np.where(cpl, (c + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a), c / a)
        d = np.where(cpl, a - p_w / (vb * vb), a)
    return vb, d, disc


def coupling_numbers(converters, model: dict) -> np.ndarray:
    """``kappa_k = T / (C_k (r_1 + r_2))`` of each converter on the preset ``model``."""
    t_s = 1.0 / float(model["fs_hz"])
    r = sum(c.cable_ohm for c in converters)
    return np.array([t_s / (c.plant(model)["c_f"] * r) for c in converters])


# ----------------------------------------------------------------------------------- results
@dataclass
class BusResult:
    """Traces at the sample instants ``t_s = k T``: per converter arrays of shape (n+1, 2, B)
    (``vc_v``, ``il_a``, ``io_a`` its cable current, ``vref_v`` its drooped reference, ``s`` the
    applied switch state or duty), per bus (n+1, B) ``vbus_v`` and ``vref_bus_v`` (the scenario's
    reference). Buses shorter than the batch are NaN after their end, a diverged one after that."""

    buses: list[BusScenario]
    controllers: tuple[str, str]
    pwm: tuple[bool, bool]
    t_s: np.ndarray
    vbus_v: np.ndarray
    vref_bus_v: np.ndarray
    vc_v: np.ndarray
    il_a: np.ndarray
    io_a: np.ndarray
    vref_v: np.ndarray
    s: np.ndarray
    n_steps: np.ndarray
    diverged: np.ndarray
    diverged_at_s: np.ndarray
    load_cut_at_s: np.ndarray
    load_cuts: np.ndarray
    collapses: np.ndarray  # cut-outs for want of a real root (the load asked more than the cables give)

    @property
    def label(self) -> str:
        return "+".join(self.controllers)

    def to_pandas(self) -> pd.DataFrame:
        """One row per bus and sample: scenario, t_s, vref_v, vbus_v, then per converter k = 1, 2
        ``vc{k}_v``, ``il{k}_a``, ``io{k}_a``, ``vref{k}_v``, ``s{k}``."""
        frames = []
        for b, bus in enumerate(self.buses):
            n = int(self.n_steps[b]) + 1
            cols = {
                "scenario": bus.name,
                "t_s": self.t_s[:n],
                "vref_v": self.vref_bus_v[:n, b],
                "vbus_v": self.vbus_v[:n, b],
            }
            for k in range(N_CONVERTERS):
                for name, arr in (
                    ("vc", self.vc_v),
                    ("il", self.il_a),
                    ("io", self.io_a),
                    ("vref", self.vref_v),
                ):
                    unit = "a" if name in ("il", "io") else "v"
                    cols[f"{name}{k + 1}_{unit}"] = arr[:n, k, b]
                cols[f"s{k + 1}"] = self.s[:n, k, b]
            frames.append(pd.DataFrame(cols))
        return pd.concat(frames, ignore_index=True)

    def metrics(self, band: float = 0.02, steady_window_s: float = 0.01, diverge_v: float = 1000.0):
        """Long form (controller, scenario, segment, metric, value), per segment:

        * ``vbus_sse_v``, ``vbus_ripple_pp_v``, ``vbus_settling_s``, ``vbus_undershoot_pct``,
          ``vbus_overshoot_pct``: :func:`boostnet.metrics.run_metrics` of the bus voltage against
          the scenario's reference (steady window: the last ``steady_window_s`` of the segment);
        * ``io1_a``, ``io2_a``: each converter's mean output current over the steady window,
          ``share1_pct`` = 100 io_1/(io_1 + io_2), ``ideal_share1_pct`` (:meth:`BusScenario.ideal_share`)
          and ``share_err_pp`` = share1 - ideal (percentage points);
        * ``v1_err_v``, ``v2_err_v``: each converter's mean ``v_k - vref_k`` over the steady window
          (its own regulation error against its drooped reference, what moves the share);
        * segment 0, the whole run: ``load_cuts``, ``load_cut_at_s``, ``collapses``, ``diverged``.
        """
        rows = []
        keep = {
            "steady_state_error_v": "vbus_sse_v",
            "ripple_pp_v": "vbus_ripple_pp_v",
            "settling_time_s": "vbus_settling_s",
            "undershoot_pct": "vbus_undershoot_pct",
            "overshoot_pct": "vbus_overshoot_pct",
        }
        for b, bus in enumerate(self.buses):
            n = int(self.n_steps[b]) + 1
            t = self.t_s[:n]
            events = bus.scenario.event_times()
            vb, vr = self.vbus_v[:n, b], self.vref_bus_v[:n, b]
            io = self.io_a[:n, :, b]
            base = run_metrics(
                t,
                vb,
                io.sum(axis=1),
                self.s[:n, 0, b],
                vr,
                events,
                band=band,
                steady_window_s=steady_window_s,
                diverge_v=diverge_v,
            )
            seg_rows = {}
            for r in base:
                if r["metric"] in keep:
                    seg_rows.setdefault(r["segment"], []).append((keep[r["metric"]], r["value"]))
            dt = (t[-1] - t[0]) / (n - 1)
            ideal = 100.0 * bus.ideal_share()
            for g, (lo, hi) in enumerate(segment_bounds(t, events)):
                m = min(max(int(round(steady_window_s / dt)), 1), hi - lo)
                w = slice(hi - m, hi)
                i1, i2 = (float(np.mean(io[w, k])) for k in range(N_CONVERTERS))
                share = 100.0 * i1 / (i1 + i2) if i1 + i2 != 0 else math.nan
                errs = [
                    float(np.mean(self.vc_v[w, k, b] - self.vref_v[w, k, b])) for k in range(N_CONVERTERS)
                ]
                out = seg_rows.get(g, []) + [
                    ("io1_a", i1),
                    ("io2_a", i2),
                    ("share1_pct", share),
                    ("ideal_share1_pct", ideal),
                    ("share_err_pp", share - ideal),
                    ("v1_err_v", errs[0]),
                    ("v2_err_v", errs[1]),
                ]
                if g == 0:
                    out += [
                        ("load_cuts", float(self.load_cuts[b])),
                        ("load_cut_at_s", float(self.load_cut_at_s[b])),
                        ("collapses", float(self.collapses[b])),
                        ("diverged", float(self.diverged[b])),
                    ]
                rows += [(self.label, bus.name, g, k, float(v)) for k, v in out]
        return pd.DataFrame(rows, columns=["controller", "scenario", "segment", "metric", "value"])

    def table(self, **options) -> str:
        """:meth:`metrics` per bus and segment as aligned plain text."""
        m = self.metrics(**options)
        cols = [
            ("scenario", "name", ""),
            ("seg", "segment", ""),
            ("Vref (V)", "vref", "{:.1f}"),
            ("bus err (V)", "vbus_sse_v", "{:+.3f}"),
            ("ripple (V)", "vbus_ripple_pp_v", "{:.4f}"),
            ("settle (ms)", "vbus_settling_s", "{:.1f}"),
            ("io1 (A)", "io1_a", "{:.3f}"),
            ("io2 (A)", "io2_a", "{:.3f}"),
            ("share1 (%)", "share1_pct", "{:.2f}"),
            ("ideal (%)", "ideal_share1_pct", "{:.2f}"),
            ("err (pp)", "share_err_pp", "{:+.2f}"),
            ("v1-vref1 (V)", "v1_err_v", "{:+.3f}"),
            ("v2-vref2 (V)", "v2_err_v", "{:+.3f}"),
        ]
        lines = []
        for b, bus in enumerate(self.buses):
            n = int(self.n_steps[b]) + 1
            t = self.t_s[:n]
            for g, (lo, _) in enumerate(segment_bounds(t, bus.scenario.event_times())):
                d = m[(m["scenario"] == bus.name) & (m["segment"] == g)].set_index("metric")["value"]
                row = []
                for _, key, fmt in cols:
                    if key == "name":
                        row.append(bus.name)
                    elif key == "segment":
                        row.append(str(g))
                    elif key == "vref":
                        row.append(fmt.format(bus.scenario.vref_v.at(t[lo])))
                    else:
                        v = float(d.get(key, math.nan))
                        if key == "vbus_settling_s":
                            v *= 1e3
                        row.append("-" if not math.isfinite(v) else fmt.format(v))
                lines.append(row)
        head = [c[0] for c in cols]
        width = [max(len(x) for x in col) for col in zip(head, *lines)]

        def fmt_row(row):
            return "  ".join(x.ljust(w) if j < 2 else x.rjust(w) for j, (x, w) in enumerate(zip(row, width)))

        out = [f"controllers: {self.controllers[0]} (converter 1), {self.controllers[1]} (converter 2)"]
        out += [fmt_row(head), "  ".join("-" * w for w in width), *(fmt_row(r) for r in lines)]
        for b, bus in enumerate(self.buses):
            if self.load_cuts[b]:
                out.append(
                    f"{bus.name}: the load's I/P part cut out {plural(int(self.load_cuts[b]), 'time')}, first at "
                    f"{self.load_cut_at_s[b]:.4f} s ({int(self.collapses[b])} for want of a bus voltage root)"
                )
            if self.diverged[b]:
                out.append(f"{bus.name}: diverged at {self.diverged_at_s[b]:.6f} s (NaN from then on)")
        return "\n".join(out)

    def figure(self, b: int = 0, dpi: int = 100) -> bytes:
        """PNG bytes: bus voltage (and reference) above, both output currents below."""
        import io as _io

        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        bus = self.buses[b]
        n = int(self.n_steps[b]) + 1
        t = self.t_s[:n]
        fig = Figure(figsize=(9, 6), dpi=dpi)
        FigureCanvasAgg(fig)
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.plot(t, self.vbus_v[:n, b], lw=0.8, label="bus voltage")
        ax1.plot(t, self.vref_bus_v[:n, b], "k--", lw=0.8, label="Vref")
        for k in range(N_CONVERTERS):
            ax1.plot(t, self.vc_v[:n, k, b], lw=0.6, alpha=0.7, label=f"v{k + 1} ({self.controllers[k]})")
            ax2.plot(t, self.io_a[:n, k, b], lw=0.8, label=f"io{k + 1} ({self.controllers[k]})")
        vref = float(np.nanmax(self.vref_bus_v[:n, b]))
        ax1.set_ylim(min(float(np.nanmin(self.vbus_v[:n, b])), vref) - 2.0, 1.1 * vref)
        ax1.set_ylabel("V")
        ax2.set_ylabel("A")
        ax2.set_xlabel("t (s)")
        ax1.set_title(f"{bus.name}: {self.label}".replace("$", r"\$"))
        for ax in (ax1, ax2):
            ax.grid(alpha=0.3)
            ax.legend(loc="lower right", fontsize=8)
        buf = _io.BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()

    def plot(self, path, b: int = 0, dpi: int = 100) -> Path:
        from . import artifact_io

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        artifact_io.write_bytes(self.figure(b, dpi), path)
        return path


# ----------------------------------------------------------------------------------- simulation
def _groups(controllers) -> list[tuple[Controller, list[int]]]:
    """(controller, its converters) for each distinct controller object."""
    if isinstance(controllers, Controller):
        controllers = [controllers] * N_CONVERTERS
    controllers = list(controllers)
    if len(controllers) != N_CONVERTERS or not all(isinstance(c, Controller) for c in controllers):
        raise ConfigError(
            "controllers", controllers, f"one Controller, or {N_CONVERTERS} (one per converter)"
        )
    out: list[tuple[Controller, list[int]]] = []
    for k, c in enumerate(controllers):
        for ctrl, ks in out:
            if ctrl is c:
                ks.append(k)
                break
        else:
            out.append((c, [k]))
    return out


def _check_buses(buses, model: dict, t_s: float) -> None:
    """Each bus's timing, and its coupling numbers within MAX_COUPLING (ConfigError otherwise)."""
    fs = 1.0 / t_s
    for bus in buses:
        bus.scenario.check_timing(fs, f"bus {bus.name}")
        kappa = coupling_numbers(bus.converters, model)
        if np.any(kappa > MAX_COUPLING):
            k = int(np.argmax(kappa))
            c_f = bus.converters[k].plant(model)["c_f"]
            r = sum(c.cable_ohm for c in bus.converters)
            raise ConfigError(
                f"bus {bus.name}: converters[*].cable_ohm (sum)",
                float(f"{r:.6g}"),
                f"cables of at least {t_s / (MAX_COUPLING * c_f):.4g} ohm together at C = {c_f:g} F, "
                f"fs = {fs:g} Hz: T / (C (r_1 + r_2)) <= {MAX_COUPLING} (beyond, the cable equalises the "
                "capacitors within a few periods and the per-period splitting is no longer accurate)",
            )


def _rows(x):
    """Per bus (B,) -> per plant row (2B,), converter-major."""
    return np.concatenate((x, x))


class _BusNetwork:
    """The load part of a bus batch: the cables, the bus node and its shared ZIP load, which couple
    each bus's two rows. Per period it linearises every row's output current about the period's
    start (conductance ``g``, sink ``j``; module docstring) and applies the I/P part's cut-outs."""

    def __init__(self, conv, scen, t_s: float):
        nb = len(scen)
        self.nb, self.t_s = nb, t_s
        self.r = np.array([[c.cable_ohm for c in conv[k]] for k in range(N_CONVERTERS)])  # (2, B)
        self.r_row = self.r.ravel()
        self.droop = np.array([[c.droop_ohm for c in conv[k]] for k in range(N_CONVERTERS)]).ravel()
        self.vref = np.array([sc.vref_v.value[0] for sc in scen], dtype=np.float64)
        self.vin = np.array([sc.vin_v.value[0] for sc in scen], dtype=np.float64)
        with np.errstate(divide="ignore"):
            self.gr = np.array(
                [0.0 if math.isinf(sc.load_ohm.value[0]) else 1.0 / sc.load_ohm.value[0] for sc in scen]
            )
        self.ip = IPLoad(scen, t_s)  # the shared load's I and P parts, one per bus
        self.collapses = np.zeros(nb, dtype=np.int64)

    def event(self, signal: str, idx, vals) -> bool:
        """A scheduled step of the bus's inputs; True when it changed the input EMF."""
        if signal == "vref_v":
            self.vref[idx] = vals
        elif signal == "vin_v":
            self.vin[idx] = vals
            return True
        elif signal == "load_ohm":
            self.gr[idx] = np.where(np.isinf(vals), 0.0, 1.0 / vals)
        else:
            self.ip.event(signal, idx, vals)
        return False

    def linearise(self, k_step: int, vc):
        """The bus at the period start (cut-outs applied) and each row's (g, j, io)."""
        v2, ip = vc.reshape(N_CONVERTERS, self.nb), self.ip
        vb, d, disc = bus_voltage(v2, self.r, self.gr, *ip.drawing())
        new = ~ip.cut & ip.drawn() & ((disc < 0) | (vb < ip.cutout))
        if new.any():
            self.collapses[new & (disc < 0)] += 1
            ip.cut_out(np.flatnonzero(new), k_step)
            vb, d, disc = bus_voltage(v2, self.r, self.gr, *ip.drawing())
        io = (vc - _rows(vb)) / self.r_row
        g = (1.0 - 1.0 / (self.r_row * _rows(d))) / self.r_row
        return vb, g, io - g * vc, io


class _BusBatch:
    """B bus scenarios as 2B coupled rows of the one loop (:func:`boostnet.simulation.run_periods`):
    the :class:`_BusNetwork` load part, the :class:`boostnet.simulation.Plant`, each controller's
    view of its converters' rows, and the traces."""

    def __init__(self, buses, groups, model: dict, t_s: float, pwm: bool):
        conv = [[bus.converters[k] for bus in buses] for k in range(N_CONVERTERS)]  # [k][b]
        plants = [[c.plant(model) for c in conv[k]] for k in range(N_CONVERTERS)]
        p = PlantParams(
            *(
                np.array([pl[key] for k in range(N_CONVERTERS) for pl in plants[k]])
                for key in ("l_h", "c_f", "rl_ohm")
            )
        )
        check_resolvable(p, t_s)
        scen = [bus.scenario for bus in buses]
        self.n_each = np.array([sc.n_steps(t_s) for sc in scen])
        self.n = n = int(self.n_each.max())
        self.t_s, nb = t_s, len(scen)
        self.net = net = _BusNetwork(conv, scen, t_s)
        vc = _rows(np.array([sc.initial.get("vc_v", sc.vin_v.value[0]) for sc in scen], dtype=np.float64))
        il = _rows(np.array([sc.initial.get("il_a", 0.0) for sc in scen], dtype=np.float64))
        self.vb, g, j, self.io = net.linearise(0, vc)
        self.plant = Plant(vc, il, _rows(net.vin), g, p, t_s, pwm=pwm, j=j)
        self.all_rows = np.arange(N_CONVERTERS * nb)
        self.views = []  # (controller, its rows, its context, the context's own row numbers)
        for ctrl, ks in groups:
            idx = np.concatenate([np.arange(k * nb, (k + 1) * nb) for k in ks])
            ctx = ControlContext.at(p.take(idx), self.io[idx] / vc[idx], self.plant.vin[idx].copy(), t_s)
            ctrl.reset(ctx)
            self.views.append((ctrl, idx, ctx, np.arange(idx.size)))
        self.changes = event_schedule(scen, t_s, list(range(nb)))
        shape = (n + 1, N_CONVERTERS, nb)
        self.tr = {key: np.full(shape, np.nan) for key in ("vc_v", "il_a", "io_a", "vref_v", "s")}
        self.tr_vb = np.full((n + 1, nb), np.nan)
        self.tr_vref = np.full((n + 1, nb), np.nan)
        self.u = np.zeros(N_CONVERTERS * nb)

    def inputs(self, k: int) -> None:
        net, plant = self.net, self.plant
        if k in self.changes:
            for signal, idx, vals in self.changes[k]:
                if net.event(signal, idx, vals):
                    plant.vin[:] = _rows(net.vin)
                    for _, ridx, ctx, _ in self.views:
                        ctx.vin_v[:] = plant.vin[ridx]
        if k > 0 or k in self.changes:  # (period 0's linearisation was the plant's start)
            self.vb, plant.g, plant.j, self.io = net.linearise(k, plant.vc)
        plant.refresh(self.all_rows)

    def control(self, k: int):
        plant, io, t_s, u = self.plant, self.io, self.t_s, self.u
        vc, il = plant.vc, plant.il
        vref_row = _rows(self.net.vref) - self.net.droop * io
        for ctrl, idx, ctx, local in self.views:
            ctx.g_s[:] = io[idx] / vc[idx]
            ctx.maps.update(local, ctx.model, ctx.g_s, t_s)
            u[idx] = ctrl.decide(vc[idx], il[idx], vref_row[idx], ctx)
        tr, nb = self.tr, self.net.nb
        tr["vc_v"][k] = vc.reshape(N_CONVERTERS, nb)
        tr["il_a"][k] = il.reshape(N_CONVERTERS, nb)
        tr["io_a"][k] = io.reshape(N_CONVERTERS, nb)
        tr["vref_v"][k] = vref_row.reshape(N_CONVERTERS, nb)
        tr["s"][k] = u.reshape(N_CONVERTERS, nb)
        self.tr_vb[k], self.tr_vref[k] = self.vb, self.net.vref
        return u


def simulate_bus(
    buses: list[BusScenario],
    controllers,
    model: dict,
    *,
    on_diverge: str = "record",
    diverge_v: float = 1e4,
) -> BusResult:
    """Run B bus scenarios in lock-step (2B plant rows), one switching period per iteration.

    ``controllers``: one Controller for both converters, or two (one per converter; the same object
    twice decides for both at once). ``model``: the plant preset (``l_h``, ``c_f``, ``rl_ohm``,
    ``fs_hz``) that each converter's ``*_scale`` factors multiply. ``on_diverge``: ``record`` (NaN
    from then on) or ``raise`` a SimulationError. The loop is the single-converter simulator's
    (:func:`boostnet.simulation.run_periods`), its rows coupled by the bus.
    """
    if on_diverge not in ("record", "raise"):
        raise ConfigError("on_diverge", on_diverge, "record or raise")
    if not buses:
        raise ConfigError("buses", buses, "at least one bus scenario")
    groups = _groups(controllers)
    names = [""] * N_CONVERTERS
    pwm = [False] * N_CONVERTERS
    for ctrl, ks in groups:
        for k in ks:
            names[k], pwm[k] = ctrl.name, bool(ctrl.pwm)
    t_s = 1.0 / float(model["fs_hz"])
    _check_buses(buses, model, t_s)
    system = _BusBatch(buses, groups, model, t_s, any(pwm))
    nb = len(buses)

    def describe(b, t, plant):
        return (
            f"bus {buses[b].name}, controllers {'+'.join(names)}: state left the valid range at t={t:.6f} s"
        )

    watchdog = Watchdog(
        nb,
        diverge_v,
        on_diverge,
        describe,
        unit_of=lambda bad: bad.reshape(N_CONVERTERS, nb).any(axis=0),
        rows_of=_rows,
    )
    run_periods(system.n, system, watchdog)
    tr, net = system.tr, system.net
    end_traces([*tr.values(), system.tr_vb, system.tr_vref], system.n_each, watchdog, t_s)
    return BusResult(
        buses=list(buses),
        controllers=tuple(names),
        pwm=tuple(pwm),
        t_s=np.arange(system.n + 1) * t_s,
        vbus_v=system.tr_vb,
        vref_bus_v=system.tr_vref,
        n_steps=system.n_each,
        diverged=watchdog.diverged,
        diverged_at_s=watchdog.at_s,
        load_cut_at_s=net.ip.cut_at,
        load_cuts=net.ip.cuts,
        collapses=net.collapses,
        **tr,
    )
