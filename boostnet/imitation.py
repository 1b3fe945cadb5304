"""Performs like its expert, judged in closed loop: a controller's per-segment metrics against the
expert's own on the same scenario, within stated margins.

One rule, used twice: the closed-loop selection of a network (``search.rule=closed_loop``,
``train.select=closed_loop``) on the validation scenarios, and the report's verdict "the ANN
performs like the MPC" on the paper's scenarios. Decision agreement is no part of it: a chattering
finite-control-set expert reaches the same average through many switch sequences.

Checks, per segment (``x`` the controller's value, ``y`` the expert's; :class:`Margins` holds the
numbers). Each gives a *use* of its margin, ``<= 1`` passes; the worst use over every check and
segment is a candidate's closed-loop score:

| check | passes when | use |
|---|---|---|
| ``diverged`` | the controller does not diverge | 0, or inf |
| ``settling_time_s`` | ``x <= y (1 + settling_rel) + settling_abs_s`` | ``max(0, x - y) / (y settling_rel + settling_abs_s)`` |
| ``steady_state_error_v`` | ``|x - y| <= sse_v`` | ``|x - y| / sse_v`` |
| ``overshoot_pct``, ``undershoot_pct`` | ``x <= y + overshoot_pt`` | ``max(0, x - y) / overshoot_pt`` |
| ``peak_il_a`` | ``x <= min(y (1 + peak_il_rel), max(i_max_a, y)) + peak_il_abs_a`` | ``max(0, x - y) / (limit - y)`` |

One-sided checks (settling, overshoot, undershoot, current): doing better than the expert is no
failure. A value the controller lacks where the expert has one (it never settles, its steady state is
NaN) fails (use inf); a check whose expert value is not finite does not apply (use 0), except
``diverged``. Pure numpy and pandas; no configuration system, no file I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import pandas as pd

__all__ = ["CHECKS", "Margins", "compare", "summary"]

#: The metrics compared, in report order.
CHECKS: tuple[str, ...] = (
    "diverged",
    "settling_time_s",
    "steady_state_error_v",
    "overshoot_pct",
    "undershoot_pct",
    "peak_il_a",
)


@dataclass(frozen=True)
class Margins:
    """Closed-loop margins of "performs like the expert" (defaults: ``conf/config.yaml`` imitation.margins)."""

    settling_rel: float = 0.05
    settling_abs_s: float = 0.001
    sse_v: float = 0.1
    overshoot_pt: float = 0.5
    peak_il_rel: float = 0.05
    peak_il_abs_a: float = 1.0
    i_max_a: float = 40.0

    @classmethod
    def of(cls, d) -> Margins:
        """From a mapping (or a Margins, or an object with these attributes)."""
        if isinstance(d, Margins):
            return d
        get = d.get if isinstance(d, dict) else lambda k: getattr(d, k, None)
        vals = {f.name: get(f.name) for f in fields(cls)}
        return cls(**{k: float(v) for k, v in vals.items() if v is not None})  # absent: the default

    def describe(self) -> str:
        """The rule in one line, for the report and the config's comment."""
        return (
            f"per segment against the expert: no divergence; settling ≤ expert × {1 + self.settling_rel:g} "
            f"+ {1e3 * self.settling_abs_s:g} ms; |Δ steady-state error| ≤ {self.sse_v:g} V; overshoot and "
            f"undershoot ≤ expert + {self.overshoot_pt:g} pt; peak current ≤ min(expert × {1 + self.peak_il_rel:g}, "
            f"max({self.i_max_a:g} A, expert's)) + {self.peak_il_abs_a:g} A"
        )


def _use(check: str, x: np.ndarray, y: np.ndarray, m: Margins) -> tuple[np.ndarray, np.ndarray]:
    """(use, limit) of one check, elementwise."""
    fx, fy = np.isfinite(x), np.isfinite(y)
    inf = np.full(x.shape, np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        if check == "diverged":
            return np.where(x > 0, np.inf, 0.0), np.zeros(x.shape)
        if check == "steady_state_error_v":
            lim = np.full(x.shape, m.sse_v)
            raw = np.abs(x - y) / m.sse_v
        elif check == "settling_time_s":
            allow = y * m.settling_rel + m.settling_abs_s
            lim = y + allow
            raw = np.maximum(0.0, x - y) / allow
        elif check in ("overshoot_pct", "undershoot_pct"):
            lim = y + m.overshoot_pt
            raw = np.maximum(0.0, x - y) / m.overshoot_pt
        elif check == "peak_il_a":
            lim = np.minimum(y * (1.0 + m.peak_il_rel), np.maximum(m.i_max_a, y)) + m.peak_il_abs_a
            allow = lim - y
            raw = np.where(
                x <= y, 0.0, np.where(allow > 0, (x - y) / np.where(allow > 0, allow, 1.0), np.inf)
            )
        else:
            raise ValueError(f"unknown check {check!r}; one of {CHECKS}")
    use = np.where(~fy, 0.0, np.where(~fx, inf, raw))
    return use, lim


def compare(cand: pd.DataFrame, expert: pd.DataFrame, margins) -> pd.DataFrame:
    """Every check of every candidate segment against the expert's.

    ``cand``: long-form metrics with columns ``candidate, scenario, segment, metric, value``;
    ``expert``: ``scenario, segment, metric, value`` (the same scenarios). Returns one row per
    (candidate, scenario, segment, check): ``value``, ``expert``, ``limit``, ``use``, ``ok`` (use <= 1).
    """
    m = Margins.of(margins)
    c = cand[cand["metric"].isin(CHECKS)]
    e = expert[expert["metric"].isin(CHECKS)][["scenario", "segment", "metric", "value"]]
    j = c.merge(e.rename(columns={"value": "expert"}), on=["scenario", "segment", "metric"], how="left")
    j = j.rename(columns={"metric": "check"})
    use = np.zeros(len(j))
    lim = np.zeros(len(j))
    for check in CHECKS:
        sel = (j["check"] == check).to_numpy()
        if sel.any():
            x = j.loc[sel, "value"].to_numpy(dtype=float)
            y = j.loc[sel, "expert"].to_numpy(dtype=float)
            use[sel], lim[sel] = _use(check, x, y, m)
    j = j.assign(limit=lim, use=use, ok=use <= 1.0)
    cols = ["candidate", "scenario", "segment", "check", "value", "expert", "limit", "use", "ok"]
    return j[cols].reset_index(drop=True)


def summary(checks: pd.DataFrame) -> pd.DataFrame:
    """Per candidate: ``passed`` (every check within its margin), ``worst_use`` (the largest use),
    ``n_failed`` and ``failures`` (the first three failed checks as 'check on scenario seg g (x vs y)')."""
    rows = []
    for k, d in checks.groupby("candidate", sort=True):
        bad = d[~d["ok"]]
        txt = [
            f"{r.check} on {r.scenario} seg {int(r.segment)} ({r.value:.4g} vs {r.expert:.4g})"
            for r in bad.head(3).itertuples()
        ]
        rows.append(
            {
                "candidate": k,
                "passed": bool(bad.empty),
                "worst_use": float(d["use"].max()) if len(d) else float("nan"),
                "n_failed": int(len(bad)),
                "failures": "; ".join(txt),
            }
        )
    return pd.DataFrame(rows, columns=["candidate", "passed", "worst_use", "n_failed", "failures"])
