"""The errata evidence: eq. (6) as printed, run in closed loop (it never boosts)."""

from __future__ import annotations

import math

from ..render import md_text
from .base import NOT_REPRODUCED, REPRODUCED, Claim, ClaimRow, Context, fmt_num


def _literal_row(cx: Context, run: dict, first: bool) -> Claim:
    n = int(run.get("horizon", 1))
    span = run.get("span_ms", 1e3 * n / float(cx.plant.get("fs_hz", 20000.0)))
    if first and n == 1:
        key, claim = "literal", "MPC with the cost of eq. (6), N = 1, boosts Vin to Vref"
    else:
        key, claim = (
            f"literal_N{n}",
            f"MPC with the cost of eq. (6), N = {n} ({fmt_num(span, 2, 'ms')} span), boosts Vin to Vref",
        )
    src, paper, crit = "Sec. II, eq. (6)", "regulates", "output ends above Vin + 1 V"
    ok = bool(run.get("boosted"))
    meas = (
        f"switch ON {fmt_num(100 * float(run['switch_on_share']))} % of periods, max {fmt_num(float(run['vc_max_v']), 2, 'V')}, "
        f"final {fmt_num(float(run['vc_final_v']), 2, 'V')} (Vref {fmt_num(float(run['vref_v']), 0, 'V')})"
    )
    reason = (
        ""
        if ok
        else (
            "turning the switch on lowers v(k+1) (non-minimum phase), so a voltage cost over "
            f"{fmt_num(span, 2, 'ms')} prefers OFF (the response needs ~1 ms to turn); the expert here uses the "
            f"'{md_text(cx.expert.get('cost', '?'))}' cost with N = {md_text(cx.expert.get('horizon', '?'))}"
        )
    )
    return ClaimRow(key=key, claim=claim, source=src, paper=paper, criterion=crit).verdict(
        REPRODUCED if ok else NOT_REPRODUCED,
        measured=meas,
        reason=reason,
        numbers={"measured": float(run["vc_final_v"])},
    )


def _literal_long(cx: Context) -> Claim | None:
    """Eq. (6)'s voltage cost over the long expert's span (its blocking and weighting, no other term:
    ``paper_literal.json`` "long"): does it regulate paper_normal? Only for cost ``voltage``."""
    if cx.expert.get("cost") != "voltage":
        return None
    run = (cx.art.literal or {}).get("long")
    src, paper = "Sec. II, eq. (6)", "regulates"
    tol = float(cx.tol["long_sse_v"])
    crit = f"|steady-state error| <= {fmt_num(tol, 2, 'V')} on paper_normal's start-up segment"
    if not run:
        claim = "MPC with the cost of eq. (6) over the expert's long span regulates"
        return ClaimRow(key="literal_long", claim=claim, source=src, paper=paper, criterion=crit).missing(
            "evaluate/paper_literal.json has no long-span run"
        )
    span = float(run["span_ms"])
    claim = f"MPC with the cost of eq. (6) over a {fmt_num(span, 2, 'ms')} span (move blocking) regulates"
    sse = run.get("steady_state_error_v")
    sse = float("nan") if sse is None else float(sse)
    settle = run.get("settling_time_s")
    settle = float("nan") if settle is None else float(settle)
    ok = math.isfinite(sse) and abs(sse) <= tol
    meas = (
        f"steady-state error {fmt_num(sse, 3, 'V')}, settles in {fmt_num(1e3 * settle, 1, 'ms')}, "
        f"peak {fmt_num(run.get('peak_il_a'), 1, 'A')}"
    )
    why = (
        f"N = {md_text(run['horizon'])}, blocking {md_text(run['blocking'])}"
        f"{', length-weighted' if run.get('weight_by_length') else ''}: the span outlasts the non-minimum-phase dip"
    )
    return ClaimRow(key="literal_long", claim=claim, source=src, paper=paper, criterion=crit).verdict(
        REPRODUCED if ok else NOT_REPRODUCED, measured=meas, reason=why, numbers={"measured": sse}
    )


def c_literal(cx: Context) -> list[Claim]:
    claim = "MPC with the cost of eq. (6), N = 1, boosts Vin to Vref"
    src, paper, crit = "Sec. II, eq. (6)", "regulates", "output ends above Vin + 1 V"
    lit = cx.art.literal
    if not lit:
        out = [
            ClaimRow(key="literal", claim=claim, source=src, paper=paper, criterion=crit).missing(
                "evaluate/paper_literal.json absent (evaluate.literal_check=false)"
            )
        ]
    else:
        runs = lit.get("by_horizon") or [lit]
        out = [_literal_row(cx, r, k == 0) for k, r in enumerate(runs)]
    long = _literal_long(cx)
    return out + ([long] if long is not None else [])
