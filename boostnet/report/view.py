"""Read-only views of the evaluate artifacts: metric lookup, scenario events, segment labels."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from boostnet.errors import ConfigError
from boostnet.pipeline.paths import SCENARIO_DIR
from boostnet.pipeline.registry import CONTROLLERS
from boostnet.pipeline.settings import one_or_list
from boostnet.scenario import PAPER_SCENARIOS, from_record
from boostnet.scenario import shipped_sha256 as scenario_sha256

CONTROLLER_ORDER = tuple(CONTROLLERS)
CONTROLLER_LABELS = {
    "mpc": "MPC (expert)",
    "ann_br": "ANN, Bayesian reg. (ann_br)",
    "ann_mlp": "ANN, scikit-learn MLP baseline (ann_mlp)",
    "pi_paper": "PI, paper gains (pi_paper)",
    "pi_tuned": "PI, tuned cascade (pi_tuned)",
    "fixed_duty": "open-loop duty (fixed_duty)",
}
PAPER_FIGURE = {"paper_normal": "Fig. 7", "paper_load_disconnect": "Fig. 8", "paper_load_double": "Fig. 9"}


def shipped_sha256(name) -> str | None:
    """sha256 of the shipped scenario file ``conf/scenario/<name>.yaml``, None when there is none."""
    return scenario_sha256(name, SCENARIO_DIR)


def label(controller: str) -> str:
    return CONTROLLER_LABELS.get(controller, controller)


def ordered(names, order) -> list[str]:
    names, order = list(dict.fromkeys(names)), list(dict.fromkeys(order))
    return [n for n in order if n in names] + sorted(n for n in names if n not in order)


def _num(x) -> float:
    """JSON scenario value -> float (JSON null is the open circuit, .inf)."""
    return math.inf if x is None else float(x)


def fmt_ohm(r: float) -> str:
    return "open" if not math.isfinite(r) else f"{r:.4g} Ω"


class RecordedScenario:
    """A scenario as recorded in ``evaluate/meta.json`` (the YAML schema, open circuit as null): its
    recorded values for the report's labels, its segments from the core's own parse
    (:func:`boostnet.scenario.from_record`), so that the report's segments are the simulator's."""

    def __init__(self, name: str, d: dict):
        self.name, self.d = name, d
        try:
            # its name is the report's to escape; the segments do not depend on it
            self._core = from_record(dict(d, name="recorded")) if d else None
        except ConfigError as exc:  # a record the schema refuses (edited by hand): one line
            raise ConfigError(
                f"evaluate/meta.json scenarios.{name}", "(recorded)", f"a scenario record ({exc})"
            ) from None
        self.duration_s = float(d.get("duration_s", float("nan")))
        self.steps = {
            k: [(float(t), _num(v)) for t, v in d.get(k) or []]
            for k in ("vref_v", "load_ohm", "vin_v", "load_a", "load_w")
        }
        irr = (d.get("source") or {}).get("irradiance")
        if irr:
            self.steps["irradiance"] = [(float(t), float(v)) for t, v in irr]

    @property
    def microgrid(self) -> bool:
        """A DC-microgrid scenario: a constant-current or constant-power load part, or a source model."""
        drawn = any(v > 0 for k in ("load_a", "load_w") for _, v in self.steps.get(k, []))
        return drawn or bool(self.d.get("source"))

    def value_at(self, key: str, t: float) -> float:
        val = float("nan")
        for ts, v in self.steps.get(key, []):
            if ts <= t + 1e-12:
                val = v
        return val

    def event_times(self) -> list[float]:
        return self._core.event_times() if self._core is not None else []

    def segment_start(self, seg: int) -> float:
        ev = self.event_times()
        return 0.0 if seg == 0 else ev[seg - 1]

    def segment_end(self, seg: int) -> float:
        ev = self.event_times()
        return ev[seg] if seg < len(ev) else self.duration_s

    @property
    def nominal(self) -> bool:
        """True where the controllers' model is the true plant: no mismatch, noise or delay."""
        return not self.d.get("plant") and not self.d.get("noise") and not self.d.get("delay_periods")

    def event_label(self, t: float) -> str:
        parts = []
        names = {
            "vref_v": "Vref",
            "vin_v": "Vin",
            "load_a": "I load",
            "load_w": "P load",
            "irradiance": "irradiance",
        }
        units = (("load_ohm", None), ("vref_v", "V"), ("vin_v", "V"), ("load_a", "A"), ("load_w", "W"))
        for key, unit in (*units, ("irradiance", "")):
            before, after = self.value_at(key, t - 1e-9), self.value_at(key, t)
            if any(abs(ts - t) < 1e-12 for ts, _ in self.steps.get(key, [])) and not (
                before == after or (math.isinf(before) and math.isinf(after))
            ):
                if key == "load_ohm":
                    parts.append(f"load {fmt_ohm(before)} → {fmt_ohm(after)}")
                else:
                    parts.append(f"{names[key]} {before:g} → {after:g} {unit}".rstrip())
        return ", ".join(parts) or "event"

    def segment_label(self, seg: int) -> str:
        if seg == 0:
            load = fmt_ohm(self.value_at("load_ohm", 0.0))
            extra = [
                f"{self.value_at(k, 0.0):g} {u}"
                for k, u in (("load_a", "A"), ("load_w", "W"))
                if self.value_at(k, 0.0) > 0
            ]
            if extra:
                load = " + ".join(([] if load == "open" else [load]) + extra)
            return f"0: start-up, load {load}"
        t = self.segment_start(seg)
        return f"{seg}: {t:g} s, {self.event_label(t)}"


class EvalView:
    """Lookups into ``evaluate/metrics.parquet`` plus the scenarios of ``evaluate/meta.json``."""

    def __init__(self, metrics: pd.DataFrame, evaluate_meta: dict):
        self.df = metrics
        self._v = {
            (c, s, int(g), k): float(v)
            for c, s, g, k, v in metrics[["controller", "scenario", "segment", "metric", "value"]].itertuples(
                index=False
            )
        }
        self.meta = evaluate_meta
        self._foreign: dict[str, str] = {}
        self.scenario = {n: RecordedScenario(n, d) for n, d in (evaluate_meta.get("scenarios") or {}).items()}
        self.controllers = ordered(metrics["controller"], CONTROLLER_ORDER)
        present = list(dict.fromkeys(metrics["scenario"]))
        configured = ((evaluate_meta.get("config") or {}).get("evaluate") or {}).get("scenarios") or []
        configured = one_or_list(configured)  # evaluate.scenarios=x.yaml, without brackets
        self.scenarios = ordered(
            present, PAPER_SCENARIOS + tuple(str(x) for x in configured) + tuple(self.scenario)
        )
        for s in self.scenarios:  # a scenario without meta still gets a (load-less) description
            self.scenario.setdefault(s, RecordedScenario(s, {}))

    def foreign(self, scenario: str) -> str:
        """Why ``scenario`` as evaluated is not the shipped file of that name ("" when it is): a
        shipped scenario is known by the sha256 that evaluate recorded of the bytes it read
        (``scenario_sha256`` in evaluate/meta.json), never by its name alone."""
        if scenario not in self._foreign:
            from .render import md_text  # the reason is report text; the name is data

            name = md_text(scenario)
            shipped = shipped_sha256(scenario)
            recorded = self.meta.get("scenario_sha256")
            sha = recorded.get(scenario) if isinstance(recorded, dict) else None
            if shipped is None:
                why = f"{name} is not a shipped scenario (no conf/scenario/{name}.yaml)"
            elif not isinstance(recorded, dict):
                why = (  # the same words for every scenario: the claims say it once
                    "evaluate/meta.json records no scenario_sha256, so no scenario can be shown to be "
                    "the shipped one (re-run evaluate)"
                )
            elif sha != shipped:
                got = f"sha256 {md_text(sha[:12])}…" if isinstance(sha, str) else "no sha256 recorded"
                why = f"{name} is not the shipped one ({got}, shipped {shipped[:12]}…)"
            else:
                why = ""
            self._foreign[scenario] = why
        return self._foreign[scenario]

    def shipped(self, scenario: str) -> bool:
        return not self.foreign(scenario)

    def has(self, controller: str, scenario: str | None = None) -> bool:
        if scenario is None:
            return controller in self.controllers
        return any(k[0] == controller and k[1] == scenario for k in self._v)

    def get(self, controller: str, scenario: str, segment: int, metric: str) -> float:
        return self._v.get((controller, scenario, int(segment), metric), float("nan"))

    def segments(self, scenario: str) -> list[int]:
        return sorted({k[2] for k in self._v if k[1] == scenario})

    def seg_values(self, controller: str, scenario: str, metric: str) -> list[float]:
        return [self.get(controller, scenario, g, metric) for g in self.segments(scenario)]

    def max_over_segments(self, controller: str, scenario: str, metric: str) -> float:
        vals = [v for v in self.seg_values(controller, scenario, metric) if np.isfinite(v)]
        return max(vals) if vals else float("nan")

    def sum_over_segments(self, controller: str, scenario: str, metric: str) -> float:
        vals = [v for v in self.seg_values(controller, scenario, metric) if np.isfinite(v)]
        return float(sum(vals)) if vals else float("nan")

    def diverged(self, controller: str, scenario: str) -> bool:
        by_meta = bool(((self.meta.get("diverged") or {}).get(controller) or {}).get(scenario, False))
        return by_meta or any(v == 1.0 for v in self.seg_values(controller, scenario, "diverged"))

    def failed_to_boost(self, controller: str, scenario: str) -> bool:
        return self.get(controller, scenario, 0, "failed_to_boost") == 1.0

    def segment_regulates(self, controller: str, scenario: str, segment: int, band: float) -> bool:
        """The segment's own verdict: the ``regulates`` metric (the whole oscillation window inside
        the band, no limit cycle, not diverged); metrics written before it existed fall back to
        "the steady-state error is within +-band of Vref"."""
        r = self.get(controller, scenario, segment, "regulates")
        if np.isfinite(r):
            return r == 1.0
        e = self.get(controller, scenario, segment, "steady_state_error_v")
        lim = band * abs(self.vref(scenario, segment))
        return (
            bool(np.isfinite(e) and abs(e) <= lim)
            and self.get(controller, scenario, segment, "diverged") != 1.0
        )

    def regulates(self, controller: str, scenario: str, band: float) -> tuple[bool, float]:
        """(the whole scenario: every segment regulates (:meth:`segment_regulates`) and no divergence,
        worst |steady-state error|)."""
        errs = [abs(e) for e in self.seg_values(controller, scenario, "steady_state_error_v")]
        segs = self.segments(scenario)
        ok = (
            bool(errs)
            and not self.diverged(controller, scenario)
            and all(self.segment_regulates(controller, scenario, g, band) for g in segs)
        )
        return ok, max((e for e in errs if np.isfinite(e)), default=float("nan"))

    def vref(self, scenario: str, segment: int = 0) -> float:
        sc = self.scenario[scenario]
        return sc.value_at("vref_v", sc.segment_end(segment) - 1e-9)
