"""The paper's claims beside the measured values, with verdicts computed from the numbers.

``PAPER`` holds the only hand-typed numbers of the report: quotes of the paper (the "paper"
column). ``TOLERANCES`` holds the stated acceptance margins: conf/config.yaml's ``report.tolerances``
(each explained there, each overridable). Every measured number comes from the artifacts.

Verdicts (:data:`VERDICT_RULES`, the report's first screen prints them):
* ``reproduced`` - the measured value meets the claim's rule within the stated tolerance;
* ``differs`` - the number misses the rule, but not against the claim: it errs on the claim's side
  (an accuracy above the paper's), the expert it imitates shares the deviation, or only one of the
  rule's two parts holds (the reason says which);
* ``not reproduced`` - the measurement contradicts the claim: its rule fails;
* ``not measured`` - no verdict: the artifacts needed for the check are absent or disagree with each
  other, or the scenario it needs is not the shipped one (a paper scenario counts only when evaluate
  recorded the sha256 of the shipped ``conf/scenario/<name>.yaml``: ``EvalView.foreign``);
* ``setup`` - the configuration alone fixes the claim's number or outcome (:data:`CONFIG_FIXED`):
  it is checked against that configuration, and there is nothing to reproduce. These are the
  claims whose number follows the scale (``scale=ci`` runs a shorter episode and a smaller grid),
  so they are ``setup`` at every scale, whether or not the configured value equals the paper's.

The claims by topic: :mod:`.data`, :mod:`.network`, :mod:`.literal`, :mod:`.closed_loop`,
:mod:`.loads`, :mod:`.computation`; their vocabulary in :mod:`.base`.
"""

from __future__ import annotations

from .base import (
    ANN,
    CONFIG_FIXED,
    DIFFERS,
    ERRATA,
    NOT_MEASURED,
    NOT_REPRODUCED,
    PAPER,
    REPRODUCED,
    SETUP,
    TOLERANCES,
    VERDICT_RULES,
    VERDICTS,
    Claim,
    Context,
    fmt_num,
)
from .closed_loop import c_better_than_pi, c_fsw, c_like_mpc, c_pi_overshoot, c_settle
from .computation import bench_decision_cost, c_computation
from .data import c_balance, c_rows, c_split, episode_count, expected_rows, sample_stride
from .literal import c_literal
from .loads import c_disconnect, c_double, c_offset, c_reconnect, c_reconnect_transient
from .network import c_accuracy, c_hidden, c_search_resolves


def evaluate_claims(cx: Context) -> list[Claim]:
    """Every claim of the report, in the claims table's order (a PI claim per PI evaluated)."""
    pis = [c for c in cx.ev.controllers if c.startswith("pi_")]
    out = [
        c_rows(cx),
        c_balance(cx),
        c_split(cx),
        c_hidden(cx),
        c_search_resolves(cx),
        c_accuracy(cx),
        *c_literal(cx),
        c_settle(cx),
        c_disconnect(cx),
        c_reconnect(cx),
        c_reconnect_transient(cx),
        c_double(cx),
        c_offset(cx),
    ]
    out += [c_pi_overshoot(cx, p) for p in pis] or [c_pi_overshoot(cx, "pi_paper")]
    out += [c_better_than_pi(cx, pis), c_like_mpc(cx), c_fsw(cx), *c_computation(cx)]
    return out


__all__ = [
    "ANN",
    "CONFIG_FIXED",
    "Claim",
    "Context",
    "DIFFERS",
    "ERRATA",
    "NOT_MEASURED",
    "NOT_REPRODUCED",
    "PAPER",
    "REPRODUCED",
    "SETUP",
    "TOLERANCES",
    "VERDICTS",
    "VERDICT_RULES",
    "bench_decision_cost",
    "c_disconnect",
    "episode_count",
    "evaluate_claims",
    "expected_rows",
    "fmt_num",
    "sample_stride",
]
