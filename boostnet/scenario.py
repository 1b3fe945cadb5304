"""Scenarios: piecewise-constant reference, load and input voltage over time (docs/contract.md, section 5).

A scenario file is YAML::

    name: paper_load_disconnect
    duration_s: 0.8
    vref_v: [[0.0, 95.0]]                      # [time_s, value] steps, first at t = 0
    load_ohm: [[0.0, 20.0], [0.4, .inf]]       # .inf = open circuit
    vin_v: [[0.0, 70.0]]
    plant: {}                                  # true plant parameters differing from the model
                                               # (l_h, c_f, rl_ohm; or l_scale, c_scale, rl_scale:
                                               # factors of the model's, whatever plant= is)
    initial: {vc_v: 70.0, il_a: 0.0}

Extensions of this project (all optional):
``noise: {vc_v: sigma, il_a: sigma}`` Gaussian measurement noise seen by the controller (seeded);
``delay_periods: 1`` the decision taken at sample k is applied in period k+1 (computation delay);
``random_load: {levels: 10, p_min_w: 0, p_max_w: 1500}`` replaces ``load_ohm`` by ``levels``
equal-length segments whose powers are drawn one per equal-width power bin (so the whole range is
covered) in a seeded random order; R = Vref^2 / P;
``variant_of: <name>`` the shipped scenario ``name`` on another true plant (see below).

DC-microgrid loads and sources (docs/contract.md, section 5)::

    load_ohm: [[0.0, 40.0]]                    # Z: a resistor (optional beside load_a / load_w)
    load_a: [[0.0, 2.0]]                       # I: a constant current, A >= 0
    load_w: [[0.0, 500.0], [0.02, 1000.0]]     # P: a constant power (CPL), W >= 0
    load_cutout_v: 50.0                        # the I and P parts drop out below this voltage
    source:
      r_ohm: 0.2                               # series resistance of the source (battery, cable)
      vin_ramp: true                           # vin_v is piecewise linear between its points
      pv_iv: [[0.0, 85.0], [8.0, 78.0], [10.0, 0.0]]   # PV I-V curve [current A, voltage V]
      irradiance: [[0.0, 1.0], [0.02, 0.5]]    # scales the PV curve's currents

The load draws ``v/R + I + P/v``. A load with an I or P part needs ``load_cutout_v`` (0 < it <
every Vref): held ON, the switch leaves the capacitor alone with the load and ``C dv/dt = -P/v``
reaches 0 in finite time, so a CPL without an undervoltage cut-out cannot be simulated (or built).
Below the cut-out the I and P parts are switched off (the run records when) until that part's next
scheduled step re-arms them. ``pv_iv`` replaces ``vin_v``: currents increasing from 0, voltages
falling (the open-circuit voltage first); beyond the last point the voltage stays at its value
(a bypass diode's clamp, 0 V for a curve ending at the short-circuit current).

Events take effect at the period boundary nearest to their time; :meth:`Scenario.check_timing`
refuses events closer than one period (one would be lost). A ``name`` is 1-64 letters, digits,
``_ . + -`` (it reaches file names and report tables); a ``description`` one line of at most 500
characters. A shipped name (``conf/scenario/<name>.yaml``) means that file's content: a file
elsewhere that reuses one must equal it, or declare ``variant_of`` and change only ``plant`` and
``description``; :func:`shipped_sha256` gives the hash results claimed for it should record.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import numbers
import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .constraints import Boolean, Integer, Real
from .errors import ConfigError, check_number, finite_float
from .plant import MAX_RL_OHM

#: The paper's three scenarios (Figs. 7-9), shipped in conf/scenario/.
PAPER_SCENARIOS = ("paper_normal", "paper_load_disconnect", "paper_load_double")
SCENARIO_KEYS = {
    "name",
    "duration_s",
    "vref_v",
    "load_ohm",
    "vin_v",
    "plant",
    "initial",
    "noise",
    "delay_periods",
    "random_load",
    "description",
    "variant_of",
    "load_a",
    "load_w",
    "load_cutout_v",
    "source",
}
SOURCE_KEYS = {"r_ohm", "vin_ramp", "pv_iv", "irradiance"}
MAX_IRRADIANCE = 2.0  # PV irradiance factor: 2 x the curve's (standard-test-condition) current at most
#: A source's series resistance: a battery's or cable's is milliohms to ohms; at 1 kOhm a 70 V source
#: delivers 1.2 W at most (and far beyond it the plant's coefficients overflow).
MAX_SOURCE_OHM = 1000.0
PLANT_OVERRIDE_KEYS = {"l_h", "c_f", "rl_ohm"}
#: Relative overrides: the true value is the controllers' model's times the factor, so a "+20 %"
#: scenario stays +20 % under any plant= (an absolute l_h / c_f would not).
PLANT_SCALE_KEYS = {"l_scale": "l_h", "c_scale": "c_f", "rl_scale": "rl_ohm"}


#: The true inductance (H) and capacitance (F) a scenario may give: far above a converter's (mH,
#: mF) and far below where the mode maps overflow (1e300 x the model's gave overflow warnings).
MAX_TRUE_PLANT = {"l_h": 10.0, "c_f": 100.0}
MAX_PV_A, MAX_PV_V = 1e4, 1e4  # a PV curve's short-circuit current and open-circuit voltage


def true_plant(overrides: dict, model: dict) -> dict:
    """The true ``l_h``, ``c_f``, ``rl_ohm`` of a scenario's ``plant:`` entries on the controllers'
    ``model``: an absolute entry as given, a ``*_scale`` one times the model's value (keys the
    model lacks and no entry gives are left out)."""
    out = {}
    for scale, key in PLANT_SCALE_KEYS.items():
        if key in overrides:
            out[key] = float(overrides[key])
        elif key in model:
            out[key] = float(model[key]) * float(overrides.get(scale, 1.0))
    return out


#: A scenario name reaches file names, tables in report.md and HTML: letters, digits and _ . + -
#: only, so nothing in it can break a path, a table row or the markup.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
NAME_ALLOWED = "a name of 1-64 letters, digits, '_', '.', '+' or '-', starting with a letter or digit"
MAX_DESCRIPTION = 500  # characters: one line of prose in the report
MAX_EVENTS = 10_000  # [time, value] pairs per signal: a scenario is a few steps, not a waveform
MAX_PERIODS = 2_000_000  # switching periods of one run (100 s at 20 kHz), checked before allocation
BYTES_PER_PERIOD = 400  # memory one simulated period takes (measured ~280 B for simulate; margin)
#: Measurement noise (standard deviation): beyond 100 V / 100 A it exceeds the converter's whole
#: range (95 V, tens of A), and a huge sigma overflows the squares of the metrics.
MAX_NOISE = {"vc_v": 100.0, "il_a": 100.0}
MAX_RANDOM_LEVELS = 10_000  # random_load levels (one load step each)

#: A scenario file's scalar fields and what each may be (boostnet.constraints; the step lists, maps
#: and curves have their own checks below). ``load_cutout_v``'s upper end is the scenario's lowest
#: Vref, so its constraint is made per file (:func:`_cutout`).
FIELDS = {
    "duration_s": Real(0, None, "neither"),
    "delay_periods": Integer(0, 1, allowed="0 or 1"),
    "random_load.levels": Integer(1, MAX_RANDOM_LEVELS),
    "random_load.p_min_w": Real(allowed="a finite number of watts"),
    "random_load.p_max_w": Real(allowed="a finite number of watts"),
    "source.r_ohm": Real(0, MAX_SOURCE_OHM, allowed=f"a series resistance in [0, {MAX_SOURCE_OHM:g}] ohm"),
    "source.vin_ramp": Boolean(),
}
#: What a variant of a shipped scenario may change (variant_of: the mismatch sweep's true plant).
VARIANT_KEYS = {"plant", "description", "variant_of"}


@dataclass(frozen=True)
class Steps:
    """A piecewise-constant signal: value[j] holds from time[j] until time[j+1]."""

    time_s: tuple[float, ...]
    value: tuple[float, ...]

    def at(self, t: float) -> float:
        j = int(np.searchsorted(np.asarray(self.time_s), t, side="right")) - 1
        return self.value[max(j, 0)]


@dataclass(frozen=True)
class Source:
    """The input source: a series resistance, a ramped vin_v, or a PV I-V curve (volts falling as
    the current rises) scaled in current by ``irradiance``."""

    r_ohm: float = 0.0
    vin_ramp: bool = False
    pv_iv: tuple[tuple[float, float], ...] = ()
    irradiance: Steps | None = None

    def to_dict(self) -> dict:
        out: dict = {}
        if self.r_ohm:
            out["r_ohm"] = self.r_ohm
        if self.vin_ramp:
            out["vin_ramp"] = True
        if self.pv_iv:
            out["pv_iv"] = [list(p) for p in self.pv_iv]
        if self.irradiance is not None:
            out["irradiance"] = [[t, v] for t, v in zip(self.irradiance.time_s, self.irradiance.value)]
        return out


@dataclass(frozen=True)
class Scenario:
    name: str
    duration_s: float
    vref_v: Steps
    load_ohm: Steps
    vin_v: Steps
    plant: dict = field(default_factory=dict)
    initial: dict = field(default_factory=dict)
    noise: dict = field(default_factory=dict)
    delay_periods: int = 0
    description: str = ""
    variant_of: str = ""  # a shipped scenario's name: this is it on another true plant
    load_a: Steps | None = None  # constant-current part of the load (A)
    load_w: Steps | None = None  # constant-power part (W)
    load_cutout_v: float | None = None  # the I and P parts drop out below this
    source: Source | None = None

    @property
    def zip_load(self) -> bool:
        """True where the load has a constant-current or constant-power part anywhere in the run."""
        return any(s is not None and any(v > 0 for v in s.value) for s in (self.load_a, self.load_w))

    @property
    def pv(self) -> bool:
        return self.source is not None and bool(self.source.pv_iv)

    def _signals(self) -> tuple:
        extra = (self.load_a, self.load_w, self.source.irradiance if self.source else None)
        return (self.vref_v, self.load_ohm, self.vin_v, *(s for s in extra if s is not None))

    def true_plant(self, model: dict) -> dict:
        """The true plant (``l_h``, ``c_f``, ``rl_ohm``) of this scenario on the controllers' ``model``;
        a true series resistance above MAX_RL_OHM is refused here, where a ``*_scale`` factor meets
        the model it scales (every simulator asks for the true plant through this)."""
        out = true_plant(self.plant, model)
        for key, top in MAX_TRUE_PLANT.items():  # 1e300 x the model's overflows the mode maps
            if key in out and not 0.0 < out[key] <= top:
                scale = next(k for k, v in PLANT_SCALE_KEYS.items() if v == key)
                given = scale if scale in self.plant else key
                raise ConfigError(
                    f"scenario {self.name}: plant.{given}",
                    self.plant.get(given),
                    f"a true {key} in (0, {top:g}] (here {out[key]:g})",
                )
        if not out.get("rl_ohm", 0.0) <= MAX_RL_OHM:
            key = "rl_scale" if "rl_scale" in self.plant else "rl_ohm"
            raise ConfigError(
                f"scenario {self.name}: plant.{key}",
                self.plant.get(key),
                f"a true series resistance in [0, {MAX_RL_OHM:g}] ohm (here {out['rl_ohm']:g})",
            )
        return out

    def periods(self, fs_hz: float) -> int:
        """Switching periods of one run at ``fs_hz`` (what a simulation allocates rows for)."""
        return int(round(self.duration_s * float(fs_hz)))

    def check_timing(self, fs_hz: float, where: str) -> int:
        """The run's periods at ``fs_hz``, refused (naming ``where``) beyond :data:`MAX_PERIODS`,
        below one, or where two events (or an event and the end) are closer than one period:
        both would take effect at the same period boundary and one of them would be lost."""
        n = self.duration_s * float(fs_hz)
        if not 1 <= n <= MAX_PERIODS:
            raise ConfigError(
                f"{where}: duration_s*plant.fs_hz",
                float(f"{n:.6g}"),
                f"1..{MAX_PERIODS} switching periods per run (MAX_PERIODS; {BYTES_PER_PERIOD} B each)"
                + seconds_hint(self.duration_s, lambda d: 1 <= d * float(fs_hz) <= MAX_PERIODS, n),
            )
        t_s = 1.0 / float(fs_hz)
        marks = [0.0, *self.event_times(), self.duration_s]
        for a, b in zip(marks, marks[1:]):
            if b - a < t_s * (1 - 1e-9):
                raise ConfigError(
                    f"{where}: event times",
                    [a, b],
                    f"events (and the end) at least one switching period apart (1/plant.fs_hz = {t_s:g} s)",
                )
        return int(round(n))

    def event_times(self) -> list[float]:
        """Times > 0 at which any input of the scenario changes (segment boundaries)."""
        times = set()
        for s in self._signals():
            times.update(t for t in s.time_s if t > 0)
        return sorted(times)

    def n_steps(self, t_s: float) -> int:
        return int(round(self.duration_s / t_s))

    def truncated(self, duration_s: float) -> Scenario:
        """The first ``duration_s`` seconds (e.g. a shorter training episode at scale=ci)."""

        def cut(s: Steps) -> Steps:
            keep = [j for j, t in enumerate(s.time_s) if t < duration_s]
            return Steps(tuple(s.time_s[j] for j in keep), tuple(s.value[j] for j in keep))

        extra = {k: cut(getattr(self, k)) for k in ("load_a", "load_w") if getattr(self, k) is not None}
        if self.source is not None and self.source.irradiance is not None:
            extra["source"] = dataclasses.replace(self.source, irradiance=cut(self.source.irradiance))
        return dataclasses.replace(
            self,
            duration_s=float(duration_s),
            vref_v=cut(self.vref_v),
            load_ohm=cut(self.load_ohm),
            vin_v=cut(self.vin_v),
            **extra,
        )

    def to_dict(self) -> dict:
        """The realised scenario in the YAML schema (open circuit as .inf, JSON null)."""

        def pairs(s: Steps):
            return [[t, v] for t, v in zip(s.time_s, s.value)]

        return {
            "name": self.name,
            "duration_s": self.duration_s,
            "vref_v": pairs(self.vref_v),
            "load_ohm": pairs(self.load_ohm),
            "vin_v": pairs(self.vin_v),
            "plant": dict(self.plant),
            "initial": dict(self.initial),
            "noise": dict(self.noise),
            "delay_periods": self.delay_periods,
            **({"variant_of": self.variant_of} if self.variant_of else {}),
            # The microgrid keys only where used, so a resistor-only scenario's record is unchanged.
            **{k: pairs(getattr(self, k)) for k in ("load_a", "load_w") if getattr(self, k) is not None},
            **({"load_cutout_v": self.load_cutout_v} if self.load_cutout_v is not None else {}),
            **({"source": self.source.to_dict()} if self.source is not None else {}),
        }


def _steps(raw, key: str, name: str, duration: float, positive_or_inf=False, nonneg: str = "") -> Steps:  # noqa: C901 (tools/complexity.txt)
    """``nonneg``: values finite and >= 0, the text saying what is allowed (a power, a current)."""
    where = f"scenario {name}: {key}"
    if not isinstance(raw, (list, tuple)) or not raw:
        raise ConfigError(where, raw, "a non-empty list of [time_s, value] pairs")
    if len(raw) > MAX_EVENTS:
        raise ConfigError(
            where, f"<{len(raw)} steps>", f"at most {MAX_EVENTS} [time_s, value] steps (MAX_EVENTS)"
        )
    times, values = [], []
    for pair in raw:
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ConfigError(where, pair, "a list of [time_s, value] pairs")
        if any(isinstance(x, bool) or not isinstance(x, numbers.Real) for x in pair):  # true, "95": no
            raise ConfigError(where, pair, "numbers in each [time_s, value] pair")
        try:
            t, v = float(pair[0]), float(pair[1])
        except OverflowError:  # an integer too large for a float
            raise ConfigError(where, pair, "finite numbers in each [time_s, value] pair") from None
        times.append(t)
        values.append(v)
    if times[0] != 0.0:
        raise ConfigError(where, raw, "a first step at time 0.0")
    if any(b <= a for a, b in zip(times, times[1:])):
        raise ConfigError(where, times, "strictly increasing (sorted) step times")
    if any(not (0.0 <= t < duration) for t in times):
        raise ConfigError(where, times, f"step times inside [0, duration_s={duration})")
    for v in values:
        if nonneg:
            if not math.isfinite(v) or v < 0:
                raise ConfigError(where, v, nonneg)
        elif positive_or_inf:
            if math.isnan(v) or v <= 0:
                raise ConfigError(where, v, "a load > 0 ohm or .inf (open circuit)")
        elif not math.isfinite(v) or v <= 0:
            raise ConfigError(where, v, "a finite value > 0")
    return Steps(tuple(times), tuple(values))


def _random_load(spec, name, duration, vref: Steps, rng: np.random.Generator) -> Steps:
    where = f"scenario {name}: random_load"
    if not isinstance(spec, dict) or set(spec) - {"levels", "p_min_w", "p_max_w"}:
        raise ConfigError(where, spec, "a mapping with keys levels, p_min_w, p_max_w")
    lo, hi = (
        float(FIELDS[f"random_load.{key}"](f"{where}.{key}", spec.get(key, default)))
        for key, default in (("p_min_w", 0.0), ("p_max_w", 1500.0))
    )
    levels = FIELDS["random_load.levels"](f"{where}.levels", spec.get("levels", 10))
    if not (0.0 <= lo < hi and math.isfinite(hi)):
        raise ConfigError(where, spec, "0 <= p_min_w < p_max_w < inf")
    edges = np.linspace(lo, hi, levels + 1)
    powers = rng.uniform(edges[:-1], edges[1:])
    rng.shuffle(powers)
    times = [duration * j / levels for j in range(levels)]
    ohms = [vref.at(t) ** 2 / p if p > 0 else math.inf for t, p in zip(times, powers)]
    return Steps(tuple(times), tuple(float(r) for r in ohms))


def _float_map(raw, where: str, allowed: set[str], positive: bool) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(where, raw, f"a mapping with keys from {sorted(allowed)}")
    out = {}
    for k, v in raw.items():
        if k not in allowed:
            raise ConfigError(f"{where}.{k}", v, f"one of the keys {sorted(allowed)}")
        if isinstance(v, bool) or not isinstance(v, numbers.Real):  # true is no number, nor is "1"
            raise ConfigError(f"{where}.{k}", v, "a number")
        out[k] = check_number(
            f"{where}.{k}",
            v,
            (lambda x: x > 0) if positive else (lambda x: x >= 0),
            "a finite number > 0" if positive else "a finite number >= 0",
            kind=numbers.Real,
        )
    return out


def from_record(d: dict) -> Scenario:
    """A scenario as a stage recorded it (:meth:`Scenario.to_dict` in a JSON meta, where an open
    circuit's .inf became null), parsed by :func:`parse_scenario` with every rule of the schema."""
    d = dict(d)
    d["load_ohm"] = [[t, math.inf if v is None else v] for t, v in d.get("load_ohm") or []]
    return parse_scenario(d)


def parse_scenario(  # noqa: C901 (tools/complexity.txt)
    raw: dict, rng: np.random.Generator | None = None, default_vin_v: float = 70.0
) -> Scenario:
    """Validate a scenario mapping and build a :class:`Scenario` (one clear error otherwise)."""
    if not isinstance(raw, dict):
        shown = (
            raw
            if len(repr(raw)) <= 80
            else f"{repr(raw)[:60]}... ({type(raw).__name__}, {len(repr(raw))} characters)"
        )
        raise ConfigError(
            "scenario", shown, "a YAML mapping (see the scenario schema in docs/configuration.md)"
        )
    name = raw.get("name", "unnamed")
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError("scenario: name", name, NAME_ALLOWED)
    unknown = set(raw) - SCENARIO_KEYS
    if unknown:
        raise ConfigError(
            f"scenario {name}", sorted(map(str, unknown))[0], f"one of the keys {sorted(SCENARIO_KEYS)}"
        )
    duration = float(FIELDS["duration_s"](f"scenario {name}: duration_s", raw.get("duration_s")))
    vref = _steps(raw.get("vref_v"), "vref_v", name, duration)
    source = _source(raw.get("source"), name, duration, raw.get("vin_v"))
    if source is not None and source.pv_iv:
        vin = Steps((0.0,), (source.pv_iv[0][1],))  # the open-circuit voltage: the input's nominal
    else:
        vin = _steps(raw.get("vin_v", [[0.0, default_vin_v]]), "vin_v", name, duration)
    load_a = (
        _steps(raw["load_a"], "load_a", name, duration, nonneg="a current >= 0 A (finite)")
        if "load_a" in raw
        else None
    )
    load_w = (
        _steps(
            raw["load_w"],
            "load_w",
            name,
            duration,
            nonneg="a power >= 0 W (finite; a load draws power, sources go under source:)",
        )
        if "load_w" in raw
        else None
    )
    if "random_load" in raw:
        if "load_ohm" in raw:
            raise ConfigError(
                f"scenario {name}: load_ohm",
                raw["load_ohm"],
                "no load_ohm beside random_load (one or the other)",
            )
        if rng is None:
            rng = np.random.default_rng(0)
        load = _random_load(raw["random_load"], name, duration, vref, rng)
    elif "load_ohm" not in raw and (load_a is not None or load_w is not None):
        load = Steps((0.0,), (math.inf,))  # an I and/or P load alone
    else:
        load = _steps(raw.get("load_ohm"), "load_ohm", name, duration, positive_or_inf=True)
    # A boost converter cannot step down: Vref must exceed Vin at every change of either (with a
    # ramp, Vin is linear between its points: also at the end of each reference's segment).
    ramp = source is not None and source.vin_ramp
    marks = sorted(set(vref.time_s) | set(vin.time_s))
    checks = [(t, vref.at(t)) for t in marks]
    if ramp:
        checks += [(b, vref.at(a)) for a, b in zip(marks, [*marks[1:], duration])]
    for t, ref in checks:
        v_in = float(np.interp(t, vin.time_s, vin.value)) if ramp else vin.at(t)
        if ref <= v_in:
            raise ConfigError(
                f"scenario {name}: vref_v",
                ref,
                f"a reference above the input voltage ({v_in} V at t={t} s): a boost converter cannot step down",
            )
    plant = _float_map(
        raw.get("plant"),
        f"scenario {name}: plant",
        PLANT_OVERRIDE_KEYS | set(PLANT_SCALE_KEYS),
        positive=False,
    )
    for k in ("l_h", "c_f", *PLANT_SCALE_KEYS):
        if k in plant and plant[k] <= 0:
            raise ConfigError(f"scenario {name}: plant.{k}", plant[k], "a finite number > 0")
    for scale, key in PLANT_SCALE_KEYS.items():
        if scale in plant and key in plant:
            raise ConfigError(
                f"scenario {name}: plant.{scale}",
                plant[scale],
                f"either plant.{key} (absolute) or plant.{scale} (a factor of the model's {key}), not both",
            )
    initial = _float_map(raw.get("initial"), f"scenario {name}: initial", {"vc_v", "il_a"}, positive=False)
    noise = _float_map(raw.get("noise"), f"scenario {name}: noise", {"vc_v", "il_a"}, positive=False)
    for k, v in noise.items():
        if v > MAX_NOISE[k]:
            raise ConfigError(
                f"scenario {name}: noise.{k}", v, f"a standard deviation in [0, {MAX_NOISE[k]:g}]"
            )
    cutout = _cutout(raw, name, load_a, load_w, vref)
    delay = FIELDS["delay_periods"](f"scenario {name}: delay_periods", raw.get("delay_periods", 0))
    return Scenario(
        name=name,
        duration_s=duration,
        vref_v=vref,
        load_ohm=load,
        vin_v=vin,
        plant=plant,
        initial=initial,
        noise=noise,
        delay_periods=delay,
        description=_description(raw.get("description", ""), name),
        variant_of=_variant_of(raw.get("variant_of", ""), name),
        load_a=load_a,
        load_w=load_w,
        load_cutout_v=cutout,
        source=source,
    )


def _cutout(raw: dict, name: str, load_a, load_w, vref: Steps) -> float | None:
    where = f"scenario {name}: load_cutout_v"
    drawn = any(s is not None and any(v > 0 for v in s.value) for s in (load_a, load_w))
    if "load_cutout_v" not in raw or raw["load_cutout_v"] is None:
        if drawn:
            raise ConfigError(
                where,
                raw.get("load_cutout_v", "(missing)"),
                "a cut-out voltage in (0, min Vref) beside load_w / load_a: held ON, the switch leaves "
                "the load alone on the capacitor and C dv/dt = -P/v reaches 0 in finite time",
            )
        return None
    lo = min(vref.value)
    allowed = f"a voltage in (0, {lo:g}) (the lowest Vref): a cut-out above 0 V"
    return float(Real(0, lo, "neither", allowed=allowed)(where, raw["load_cutout_v"]))


def _source(raw, name: str, duration: float, vin_raw) -> Source | None:
    where = f"scenario {name}: source"
    if raw is None:
        return None
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(where, raw, f"a mapping with keys from {sorted(SOURCE_KEYS)}")
    for k in raw:
        if k not in SOURCE_KEYS:
            raise ConfigError(f"{where}.{k}", raw[k], f"one of the keys {sorted(SOURCE_KEYS)}")
    r = FIELDS["source.r_ohm"](f"{where}.r_ohm", raw.get("r_ohm", 0.0))
    ramp = FIELDS["source.vin_ramp"](f"{where}.vin_ramp", raw.get("vin_ramp", False))
    pv = _pv_curve(raw["pv_iv"], f"{where}.pv_iv") if "pv_iv" in raw else ()
    # vin_v beside a curve only as Scenario.to_dict writes it: the curve's open-circuit voltage.
    has_vin = vin_raw is not None and vin_raw != [[0.0, pv[0][1]]] if pv else False
    if pv and (has_vin or ramp):
        key = "vin_ramp" if ramp else "vin_v"
        raise ConfigError(
            f"scenario {name}: {key}",
            vin_raw if key == "vin_v" else ramp,
            f"no {key} beside source.pv_iv (the curve is the input voltage)",
        )
    irr = None
    if "irradiance" in raw:
        if not pv:
            raise ConfigError(
                f"{where}.irradiance", raw["irradiance"], "source.pv_iv beside it (it scales the curve)"
            )
        irr = _steps(raw["irradiance"], "source.irradiance", name, duration)
        if any(v > MAX_IRRADIANCE for v in irr.value):
            raise ConfigError(f"{where}.irradiance", max(irr.value), f"factors in (0, {MAX_IRRADIANCE:g}]")
    return Source(r_ohm=float(r), vin_ramp=ramp, pv_iv=pv, irradiance=irr)


def _pv_curve(raw, where: str) -> tuple[tuple[float, float], ...]:
    shape = "a list of >= 2 [current A, voltage V] points, currents rising from 0, voltages falling"
    if not isinstance(raw, (list, tuple)) or not 2 <= len(raw) <= MAX_EVENTS:
        raise ConfigError(where, raw if not isinstance(raw, (list, tuple)) else f"<{len(raw)} points>", shape)
    pts = []
    for p in raw:
        if (
            not isinstance(p, (list, tuple))
            or len(p) != 2
            or any(isinstance(x, bool) or not isinstance(x, numbers.Real) for x in p)
            or any(finite_float(x) is None for x in p)
        ):
            raise ConfigError(where, p, shape)
        pts.append((float(p[0]), float(p[1])))
    i, v = zip(*pts)
    if i[0] != 0.0 or any(b <= a for a, b in zip(i, i[1:])):
        raise ConfigError(
            where, list(i), "currents strictly increasing from 0.0 (the first point is open circuit)"
        )
    if any(b > a for a, b in zip(v, v[1:])) or v[-1] < 0 or not v[0] > 0:
        raise ConfigError(
            where,
            list(v),
            "a monotone curve: voltages falling (never rising) as the current rises, >= 0 V, the first > 0",
        )
    if v[0] == v[-1]:
        raise ConfigError(where, list(v), "a curve that falls somewhere (a flat one is vin_v)")
    if i[-1] > MAX_PV_A or v[0] > MAX_PV_V:  # 1e308 A overflows the curve's slopes
        raise ConfigError(
            where, [i[-1], v[0]], f"currents up to {MAX_PV_A:g} A and voltages up to {MAX_PV_V:g} V"
        )
    return tuple(pts)


def _description(v, name: str) -> str:
    where = f"scenario {name}: description"
    if not isinstance(v, str) or len(v) > MAX_DESCRIPTION:
        shown = v if not isinstance(v, str) else f"<{len(v)} characters>"
        raise ConfigError(where, shown, f"a string of at most {MAX_DESCRIPTION} characters")
    # Control characters (line breaks, escapes) would break the one-line report text it lands in.
    if any(unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp") for c in v):
        raise ConfigError(where, v, "one line of text without control characters")
    return v


def _variant_of(v, name: str) -> str:
    if v != "" and v != name:
        raise ConfigError(
            f"scenario {name}: variant_of", v, f"the scenario's own (shipped) name '{name}', or no variant_of"
        )
    return v


def seconds_hint(duration_s, fits, periods: float | None = None) -> str:
    """For a duration refused as too long that ``fits`` read as milliseconds (``duration_s: 750``
    meant as 750 ms): "; duration_s is in seconds: 750 s = 15 000 000 periods; did you mean 0.75?",
    else ""."""
    if isinstance(duration_s, bool) or not isinstance(duration_s, numbers.Real):
        return ""
    d = float(duration_s)
    if not math.isfinite(d) or d <= 0 or fits(d) or not fits(d / 1000):
        return ""
    count = f" = {round(periods):,} periods".replace(",", " ") if periods is not None else ""
    return f"; duration_s is in seconds: {d:g} s{count}; did you mean {d / 1000:g}?"


def shipped_names(scenario_dir: Path) -> list[str]:
    return sorted(p.stem for p in Path(scenario_dir).glob("*.yaml"))


def resolve_scenario_path(ref: str, scenario_dir: Path, root: Path | None = None) -> Path:
    """A scenario reference is a shipped name (conf/scenario/<name>.yaml) or a path to a YAML file."""
    ref = str(ref)
    if ref.endswith((".yaml", ".yml")) or "/" in ref:
        path = Path(ref)
        if not path.is_absolute() and root is not None:
            path = Path(root) / path
        if not path.is_file():
            raise ConfigError("scenario", ref, "an existing YAML file, or a shipped scenario name")
        return path
    path = Path(scenario_dir) / f"{ref}.yaml"
    if not path.is_file():
        names = shipped_names(scenario_dir)
        close = difflib.get_close_matches(ref, names, n=1, cutoff=0.75)
        if close:  # a mistyped name: the likely one first, the list after it
            allowed = f"a shipped name (did you mean {close[0]}?) or a path to a YAML file; shipped: {names}"
        else:
            allowed = f"one of {names} or a path to a YAML file"
        raise ConfigError("scenario", ref, allowed)
    return path


MAX_FILE_BYTES = 256_000  # a scenario is a few lines (10 000 steps: 160 kB); parsing takes ~1 s per 200 kB


MAX_YAML_DEPTH = 32  # a scenario, bus or params file nests a few levels; 400 overflow the parser's stack


class _StrictLoader(yaml.SafeLoader):
    """YAML for scenario, bus and params files: no anchors or aliases (a few bytes of aliases can
    expand to gigabytes), no duplicate keys (YAML keeps the last one silently), at most
    :data:`MAX_YAML_DEPTH` levels of nesting (deeper ones overflow the parser's recursion)."""

    KEY = "scenario"  # the name the one-line error gives the file

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            raise ConfigError(
                self.KEY, "*" + self.peek_event().anchor, "a YAML file without anchors or aliases"
            )
        event = self.peek_event()
        if getattr(event, "anchor", None):
            raise ConfigError(self.KEY, "&" + event.anchor, "a YAML file without anchors or aliases")
        depth = getattr(self, "_depth", 0)
        if depth >= MAX_YAML_DEPTH:
            raise ConfigError(
                self.KEY,
                f"{depth + 1} levels of nesting",
                f"a YAML file nested at most {MAX_YAML_DEPTH} deep",
            )
        self._depth = depth + 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth = depth

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, (str, int, float, bool)) and key is not None:
                raise ConfigError(self.KEY, key, "a YAML mapping with plain keys (names, numbers)")
            if key in seen:
                raise ConfigError(self.KEY, key, "a YAML mapping where each key appears once")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_StrictLoader.add_constructor("tag:yaml.org,2002:map", _StrictLoader.construct_mapping)


def strict_yaml(text: str, key: str = "scenario"):
    """``text`` parsed with the strict loader; any problem is one ConfigError naming ``key``."""
    loader = type("_Strict", (_StrictLoader,), {"KEY": key})
    try:
        return yaml.load(text, Loader=loader)  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as exc:
        raise ConfigError(key, "the file", f"valid YAML ({str(exc).splitlines()[0]})") from None
    except RecursionError:
        raise ConfigError(key, "the file", f"a YAML file nested at most {MAX_YAML_DEPTH} deep") from None


def read_scenario(ref: str, scenario_dir: Path, root: Path | None = None):
    """The mapping of scenario file ``ref`` (a shipped name or a path), read once: size-bounded,
    with the strict YAML loader, its name checked against the file's. :func:`parse_scenario` makes
    episodes of it (each draw of its random loads one more parse, never one more read: the episodes
    of one run cannot come from two versions of the file)."""
    path = resolve_scenario_path(ref, scenario_dir, root)
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ConfigError(
            "scenario", f"{path} ({size} bytes)", f"a scenario file of at most {MAX_FILE_BYTES} bytes"
        )
    raw = read_yaml(path)
    if isinstance(raw, dict):
        _check_identity(raw, path, Path(scenario_dir), root)
    return raw


def load_scenario(
    ref: str, scenario_dir: Path, root: Path | None = None, rng=None, default_vin_v: float = 70.0
) -> Scenario:
    return parse_scenario(read_scenario(ref, scenario_dir, root), rng=rng, default_vin_v=default_vin_v)


def read_yaml(path: Path):
    """A scenario (or bus) file's YAML, read with the strict loader (no aliases, bounded depth):
    any problem is one ConfigError line on ``scenario``."""
    try:
        return yaml.load(path.read_bytes().decode("utf-8"), Loader=_StrictLoader)  # noqa: S506 - a SafeLoader
    except UnicodeDecodeError:
        raise ConfigError("scenario", str(path), "a UTF-8 text file") from None
    except yaml.YAMLError as exc:
        raise ConfigError("scenario", str(path), f"valid YAML ({str(exc).splitlines()[0]})") from None
    except RecursionError:
        raise ConfigError(
            "scenario", str(path), f"a YAML file nested at most {MAX_YAML_DEPTH} deep"
        ) from None
    except ConfigError as exc:  # the loader's refusal names no file: name it
        if exc.key == "scenario" and str(exc.value).endswith("levels of nesting"):
            raise ConfigError("scenario", f"{path} ({exc.value})", exc.allowed) from None
        raise


def _check_identity(raw: dict, path: Path, scenario_dir: Path, root: Path | None = None) -> None:
    """A shipped name means the shipped scenario: a file elsewhere that reuses one must have the
    same content, or declare ``variant_of: <name>`` and differ only in :data:`VARIANT_KEYS` (the
    mismatch sweep's scaled true plant). Otherwise its results would pass for the shipped one's."""
    name = raw.get("name")
    shipped = (
        scenario_dir / f"{name}.yaml" if isinstance(name, str) and NAME_PATTERN.fullmatch(name) else None
    )
    if shipped is None or not shipped.is_file() or path.resolve() == shipped.resolve():
        return
    base = read_yaml(shipped)
    if raw == base:
        return
    try:  # named as the user knows it (conf/scenario/<name>.yaml), not by this machine's path
        shown = shipped.resolve().relative_to(Path(root).resolve()) if root is not None else shipped
    except ValueError:
        shown = shipped
    if raw.get("variant_of") == name:
        changed = sorted(
            k for k in set(raw) | set(base) if raw.get(k) != base.get(k) and k not in VARIANT_KEYS
        )
        if not changed:
            return
        allowed = f"a variant of {shown} that changes only {sorted(VARIANT_KEYS - {'variant_of'})}"
        raise ConfigError(f"scenario {path}: {changed[0]}", raw.get(changed[0]), allowed)
    raise ConfigError(
        f"scenario {path}: name",
        name,
        f"another name: it reuses the shipped name '{name}' but differs from {shown}",
    )


def shipped_sha256(name: str, scenario_dir: Path) -> str | None:
    """sha256 of the shipped scenario file ``name`` (conf/scenario/<name>.yaml), None if none is.

    What a shipped scenario is, by content: results claimed for it should record this hash."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        return None
    path = Path(scenario_dir) / f"{name}.yaml"
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None
