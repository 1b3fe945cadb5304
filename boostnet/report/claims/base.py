"""The claims' vocabulary: the verdicts and their rules, the paper's quoted numbers, the stated
tolerances, :class:`Claim` and the :class:`Context` the checks read, and their shared helpers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..render import md_text
from ..view import EvalView

REPRODUCED, DIFFERS, NOT_REPRODUCED, NOT_MEASURED = "reproduced", "differs", "not reproduced", "not measured"
SETUP = "setup"  # a configuration fact (the data set's size, the split): checked, but nothing to reproduce
VERDICTS = (REPRODUCED, DIFFERS, NOT_REPRODUCED, NOT_MEASURED, SETUP)

#: Each verdict's rule in one line (the report's first screen; the claims table gives each claim's
#: own rule and tolerance).
VERDICT_RULES = {
    REPRODUCED: "the measured value meets the claim's rule (column *rule*) within its stated tolerance.",
    DIFFERS: (
        "the number misses the rule, but not against the claim: it errs on the claim's side, the expert "
        "shares the deviation, or only one of the rule's two parts holds (the reason says which)."
    ),
    NOT_REPRODUCED: "the measurement contradicts the claim: its rule fails.",
    NOT_MEASURED: (
        "no verdict: the artifacts the check needs are absent or disagree with each other, or the scenario "
        "is not the shipped one."
    ),
    SETUP: (
        "the configuration alone fixes the number (it follows the scale): checked against the config, "
        "nothing to reproduce."
    ),
}


#: Quotes of the paper (Khan et al., eGrid 2021) - the "paper" column, nothing else.
PAPER = {
    "confusion_matrix": [[6342, 825], [0, 22834]],  # Fig. 6 as printed, [[tn, fp], [fn, tp]]
    "accuracy_pct": 97.0,  # abstract and Sec. III: "about 97 %"
    "accuracy_fig_pct": 97.3,  # Fig. 6, overall confusion matrix
    "hidden": 15,  # Sec. III: grid search -> 15 neurons
    "split_pct": {"train": 60.0, "test": 20.0, "val": 20.0},  # Sec. III / Fig. 5
    "settle_ms": 20.0,  # Sec. IV, Fig. 7: "around 20 ms to reach the reference value"
    "reconnect_current_a": 4.9,  # Sec. IV, Fig. 8: current after reconnecting the load
}

#: The claims whose number or outcome the configuration fixes, whatever the converter, the expert or
#: the network do - verdict ``setup`` at every scale (the reason says whether the configured value is
#: the paper's). A claim whose number is behaviour on a configured stretch (the class balance, the
#: accuracy) is not one of them.
CONFIG_FIXED = {  # key: (what the configuration fixes, the config keys that fix it)
    "dataset_rows": ("the data set's size", "simulate.duration_s × plant.fs_hz + 1"),
    "split": ("the split's shares", "split.train, split.val, split.test"),
    "hidden": (f"the selected size where the grid lacks the paper's {PAPER['hidden']}", "search.hidden"),
}


def _conf_tolerances() -> dict:
    """``report.tolerances`` of conf/config.yaml, the margins' one declaration (each explained there;
    boostnet.pipeline.settings.Tolerances says what each may be)."""
    import yaml

    from boostnet.pipeline.paths import CONF_DIR

    return dict(yaml.safe_load((CONF_DIR / "config.yaml").read_text())["report"]["tolerances"])


#: Stated acceptance margins of the verdicts: the config's defaults, where a caller gives none.
TOLERANCES = _conf_tolerances()

ANN = "ann_br"  # the paper's network (Bayesian regularisation)


@dataclass(kw_only=True)
class Claim:
    """One row of the claims table: the paper's claim, its number beside the measured one, the rule
    and the verdict with its reason (keyword fields: nine strings are unreadable by position)."""

    key: str
    claim: str
    source: str
    paper: str
    measured: str
    criterion: str
    verdict: str
    reason: str = ""
    numbers: dict = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class ClaimRow:
    """What every outcome of one claim shares: its key, the paper's claim, source and number, and the
    rule. Each outcome then gives only its verdict and what it measured (``verdict``), or why
    nothing was measured (``missing``)."""

    key: str
    claim: str
    source: str
    paper: str
    criterion: str

    def verdict(self, verdict: str, *, measured: str, reason: str = "", numbers: dict | None = None) -> Claim:
        return Claim(
            key=self.key,
            claim=self.claim,
            source=self.source,
            paper=self.paper,
            measured=measured,
            criterion=self.criterion,
            verdict=verdict,
            reason=reason,
            numbers={} if numbers is None else numbers,
        )

    def missing(self, why: str) -> Claim:
        return self.verdict(NOT_MEASURED, measured="—", reason=why)


def fmt_num(x, nd=1, unit="") -> str:
    """A number for prose: NaN/inf shown as such, units appended."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    s = f"{x:,.{nd}f}".replace(",", " ")
    return f"{s} {unit}".rstrip() if unit else s


def paper_cm_numbers() -> dict:
    (tn, fp), (fn, tp) = PAPER["confusion_matrix"]
    n = tn + fp + fn + tp
    return {
        "total": n,
        "class0_pct": 100.0 * (tn + fp) / n,
        "class1_pct": 100.0 * (fn + tp) / n,
        "accuracy_pct": 100.0 * (tn + tp) / n,
    }


@dataclass
class Context:
    """What the checks read: artifacts, the evaluate view, and the configs the data was made with."""

    art: object
    ev: EvalView
    expert: dict
    plant: dict
    tol: dict
    band: float = 0.02
    steady_window_s: float = 0.01
    osc_window_s: float = 0.2
    margins: dict | None = None  # imitation.margins the network was selected with ("performs like")


def scale_note(cx: Context, sep: str = " (", end: str = ")") -> str:
    """`` (scale ci)`` for a reason's text, or "" where the data does not record its scale."""
    name = ((cx.art.simulate_meta.get("config") or {}).get("scale") or {}).get("name")
    return f"{sep}scale {md_text(name)}{end}" if name else ""


def shipped_scenarios(cx: Context, scenarios) -> tuple[list[str], list[str]]:
    """(the shipped ones among ``scenarios``, why the others are left out: each reason once)."""
    why = list(dict.fromkeys(cx.ev.foreign(s) for s in scenarios if cx.ev.foreign(s)))
    return [s for s in scenarios if not cx.ev.foreign(s)], why


def left_out_lines(foreign: list[str]) -> list[str]:
    return [f"left out: {'; '.join(foreign)}"] if foreign else []


def segment_where(sc, pred) -> int | None:
    for g in range(1, len(sc.event_times()) + 1):
        t = sc.segment_start(g)
        if pred(sc.value_at("load_ohm", t - 1e-9), sc.value_at("load_ohm", t)):
            return g
    return None


def fragile_note(cx: Context, distance: float, margin: float, unit: str) -> str:
    """A note for a verdict whose value lies within ``fragile_share`` of its margin from the boundary."""
    share = cx.tol.get("fragile_share", TOLERANCES["fragile_share"])
    if np.isfinite(distance) and abs(distance) < share * margin:
        return f"⚠ {fmt_num(abs(distance), 2)} {unit} from flipping (under {fmt_num(100 * share, 0)} % of the margin)"
    return ""


#: docs/paper-notes.md section 2 - where the printed equations must not be implemented as printed.
ERRATA = [
    (
        "Eqs. (1)–(2) use one symbol R for both the inductor's series resistance and the load; "
        "the model here keeps two: `rl_ohm` (series) and the scenario's load resistance."
    ),
    (
        "The switched model needs the diode: switch OFF with i_L = 0 and Vin < v is the discontinuous mode "
        "(di/dt = 0, C dv/dt = −v/R_load); the inductor current never goes negative."
    ),
    (
        "Eq. (4) has the wrong sign on the T·R/L term and drops the T·Vin/L input term; forward Euler of the "
        "model gives i(k+1) = (1 − T rL/L) i(k) + (u(k) − 1)(T/L) v(k) + (T/L) Vin."
    ),
    (
        "Eq. (6), J = (V*c(k+1)² − Vc(k+1))², is dimensionally inconsistent; the text calls it the squared "
        "distance between controlled and reference signals."
    ),
    '"J represents the number of hidden layers" means the number of hidden neurons.',
    (
        "Each piecewise-affine mode is discretised exactly here (zero-order hold via the matrix exponential); "
        "forward Euler is an approximation whose error must be measured."
    ),
    (
        'Table II prints C = 100 mF; the paper\'s "no transient" observations fit 100 mF, not 100 µF '
        "(both are plant presets: `plant=paper`, `plant=paper_100uF`)."
    ),
]
