"""Claims at the load changes: disconnection, reconnection (its transient and its current), the
doubled load and the steady-state offset after each change (Sec. IV, Figs. 8-9)."""

from __future__ import annotations

import math

import numpy as np

from ..view import EvalView, fmt_ohm
from .base import (
    ANN,
    DIFFERS,
    NOT_REPRODUCED,
    PAPER,
    REPRODUCED,
    Claim,
    ClaimRow,
    Context,
    fmt_num,
    fragile_note,
    segment_where,
)


def _transient_text(ev: EvalView, c: str, sc: str, g: int) -> str:
    """One controller's transient at segment ``g``: beyond its own final value, settling to it."""
    tr = ev.get(c, sc, g, "transient_pct")
    vf = ev.vref(sc, g) + ev.get(c, sc, g, "steady_state_error_v")
    ts = ev.get(c, sc, g, "settling_final_s")
    cyc = " limit cycle" if ev.get(c, sc, g, "limit_cycle") == 1.0 else ""
    return f"{c} {fmt_num(tr, 2)} % to {fmt_num(vf, 2, 'V')} in {fmt_num(1e3 * ts, 1, 'ms')}{cyc}"


def _transient_ok(cx: Context, c: str, sc: str, g: int) -> tuple[bool, str]:
    """(the segment's transient passes, why not): transient_pct within the tolerance, settled to its
    final value, no limit cycle, not diverged."""
    ev, tol = cx.ev, cx.tol["transient_pct"]
    tr = ev.get(c, sc, g, "transient_pct")
    if ev.diverged(c, sc):
        return False, f"{c} diverges"
    if ev.get(c, sc, g, "limit_cycle") == 1.0:
        return False, f"{c} limit-cycles (period {fmt_num(1e3 * ev.get(c, sc, g, 'osc_period_s'), 1, 'ms')})"
    if not np.isfinite(ev.get(c, sc, g, "settling_final_s")):
        return False, f"{c} does not settle to a final value in the segment"
    if not (np.isfinite(tr) and tr <= tol):
        return False, f"{c} leaves the span to its final value by {fmt_num(tr, 2)} % > {fmt_num(tol)} %"
    return True, ""


TRANSIENT_RULE = (
    "transient beyond the move to its own final value ≤ {tol} % of Vref, settles to it, no limit cycle"
)


def _transient_claim(cx: Context, key, *, claim, src, paper, sc, pred, what, explain) -> Claim:
    """The "no transient" rule at the first load change ``pred`` of ``sc`` (TOLERANCES transient_pct);
    ``explain(g)`` gives the reason of a pass, from the trace's figures."""
    tol = cx.tol["transient_pct"]
    crit = TRANSIENT_RULE.format(tol=fmt_num(tol))
    event = _load_event(
        cx, key, claim=claim, source=src, paper=paper, criterion=crit, sc=sc, pred=pred, what=what
    )
    if isinstance(event, Claim):
        return event
    _, g = event
    tr = cx.ev.get(ANN, sc, g, "transient_pct")
    meas = _transient_text(cx.ev, ANN, sc, g)
    if cx.ev.has("mpc", sc):
        meas += "; MPC " + _transient_text(cx.ev, "mpc", sc, g).removeprefix("mpc ")
    ok, why = _transient_ok(cx, ANN, sc, g)
    if ok:
        reason = "; ".join(x for x in (explain(g), fragile_note(cx, tol - tr, tol, "pt")) if x)
    else:
        reason = "; ".join(x for x in (why, _startup_note(cx, sc)) if x)
    return ClaimRow(key=key, claim=claim, source=src, paper=paper, criterion=crit).verdict(
        REPRODUCED if ok else NOT_REPRODUCED, measured=meas, reason=reason, numbers={"measured": tr}
    )


def _startup_note(cx: Context, sc: str) -> str:
    """Why an event test is moot: the ANN never reached the band at start-up in this scenario."""
    if cx.ev.has(ANN, sc) and not np.isfinite(cx.ev.get(ANN, sc, 0, "settling_time_s")):
        return f"{ANN} never reaches the ±{fmt_num(100 * cx.band, 0)} % band at start-up, so the event finds it already off"
    return ""


def _load_event(cx: Context, key, *, claim, source, paper, criterion, sc: str, pred, what: str):
    """(scenario view, segment) of the first load change ``pred(before, after)`` in ``sc`` as the ANN
    ran it, or the missing-evidence Claim saying why there is none."""
    row = ClaimRow(key=key, claim=claim, source=source, paper=paper, criterion=criterion)
    if not cx.ev.has(ANN, sc) or sc not in cx.ev.scenario:
        return row.missing(f"{ANN} was not evaluated on {sc}")
    if cx.ev.foreign(sc):
        return row.missing(cx.ev.foreign(sc))
    s = cx.ev.scenario[sc]
    g = segment_where(s, pred)
    if g is None:
        return row.missing(f"{sc} has no {what}")
    return s, g


def _resting_text(cx: Context, c: str, sc: str, g: int) -> str:
    e = cx.ev.get(c, sc, g, "steady_state_error_v")
    return f"{fmt_num(cx.ev.vref(sc, g) + e, 2, 'V')} ({'+' if e >= 0 else ''}{fmt_num(e, 2, 'V')})"


def c_disconnect(cx: Context) -> Claim:
    sc = "paper_load_disconnect"

    def explain(g):
        ts = cx.ev.get(ANN, sc, g, "settling_final_s")
        mpc = f" (the MPC's: {_resting_text(cx, 'mpc', sc, g)})" if cx.ev.has("mpc", sc) else ""
        tr = cx.ev.get(ANN, sc, g, "transient_pct")
        return (
            f"from the trace: with no load the output moves in {fmt_num(1e3 * ts, 1, 'ms')} to "
            f"{_resting_text(cx, ANN, sc, g)}, the controller's no-load resting point{mpc}, and stays there, "
            f"passing it by {fmt_num(tr, 2)} % of Vref on the way: no spike of the inductor's energy; "
            "the offset is its own row"
        )

    return _transient_claim(
        cx,
        "disconnect",
        claim="No transient when the load is disconnected",
        src="Sec. IV, Fig. 8",
        paper="no transient",
        sc=sc,
        pred=lambda a, b: math.isfinite(a) and math.isinf(b),
        what="load disconnection",
        explain=explain,
    )


def c_reconnect_transient(cx: Context) -> Claim:
    sc = "paper_load_disconnect"

    def explain(g):
        dip = cx.ev.get(ANN, sc, g, "undershoot_pct")
        return f"the dip below Vref is {fmt_num(dip, 2)} % of Vref; the recovery times are beside the MPC's"

    return _transient_claim(
        cx,
        "reconnect_transient",
        claim="No transient when the load is reconnected",
        src="Sec. IV, Fig. 8",
        paper="no transient",
        sc=sc,
        pred=lambda a, b: math.isinf(a) and math.isfinite(b),
        what="load reconnection",
        explain=explain,
    )


def _load_change_segments(cx: Context) -> list[tuple[str, int, str]]:
    """(scenario, segment, label) of every load change of the shipped paper load scenarios."""
    out = []
    for sc in ("paper_load_disconnect", "paper_load_double"):
        if sc not in cx.ev.scenario or cx.ev.foreign(sc) or not cx.ev.has(ANN, sc):
            continue
        s = cx.ev.scenario[sc]
        for g in range(1, len(s.event_times()) + 1):
            t = s.segment_start(g)
            a, b = s.value_at("load_ohm", t - 1e-9), s.value_at("load_ohm", t)
            if a != b:
                out.append((sc, g, f"{sc.removeprefix('paper_load_')} {fmt_ohm(a)}→{fmt_ohm(b)}"))
    return out


def c_offset(cx: Context) -> Claim:
    """The steady-state offset after each load change, for the ANN and the MPC (issue 28, item 5)."""
    tol = cx.tol["offset_pct"]
    claim, src, paper = (
        "Keeps track of the reference after each load change",
        "Sec. IV, Figs. 8-9",
        "tracks Vref",
    )
    crit = f"|steady-state error| ≤ {fmt_num(tol)} % of Vref after every load change"
    segs = _load_change_segments(cx)
    row = ClaimRow(key="offset", claim=claim, source=src, paper=paper, criterion=crit)
    if not segs:
        return row.missing(f"{ANN} was not evaluated on a shipped paper load scenario")

    def worst(c):
        vals = [
            (abs(cx.ev.get(c, s, g, "steady_state_error_v")) / abs(cx.ev.vref(s, g)), s, g)
            for s, g, _ in segs
        ]
        vals = [v for v in vals if np.isfinite(v[0])]
        return max(vals) if len(vals) == len(segs) else (float("nan"), "", 0)

    def errors_text(c):
        return f"{c} " + ", ".join(
            f"{lab} {'+' if (e := cx.ev.get(c, s, g, 'steady_state_error_v')) >= 0 else ''}{fmt_num(e, 2, 'V')}"
            for s, g, lab in segs
        )

    meas = errors_text(ANN) + (
        f"; mpc {errors_text('mpc').removeprefix('mpc ')}"
        if all(cx.ev.has("mpc", s) for s, _, _ in segs)
        else ""
    )
    w_ann, w_mpc = (
        worst(ANN)[0],
        worst("mpc")[0] if all(cx.ev.has("mpc", s) for s, _, _ in segs) else float("nan"),
    )

    def off_pct(c, s, g):
        return 100 * abs(cx.ev.get(c, s, g, "steady_state_error_v")) / abs(cx.ev.vref(s, g))

    # the segments where the ANN is off (a NaN counts as off); the MPC off at each of them too: the
    # ANN's offset is the expert's
    off = [(s, g, lab) for s, g, lab in segs if not off_pct(ANN, s, g) <= tol]
    has_mpc = all(cx.ev.has("mpc", s) for s, _, _ in segs)
    if not off:
        verdict, reason = REPRODUCED, fragile_note(cx, tol - 100 * w_ann, tol, "pt")
    elif has_mpc and all(off_pct("mpc", s, g) > tol for s, g, _ in off):
        verdict = DIFFERS
        reason = (
            f"the expert's own offset (MPC worst {fmt_num(100 * w_mpc, 2)} % of Vref): the MPC has no integral "
            f"action, and {ANN} imitates its droop; the transient rows judge the load changes without it"
        )
        if cx.expert.get("cost") == "current_reference" and cx.expert.get("load_feedforward") is False:
            reason += " (a current reference with a constant bias, expert.load_feedforward=false)"
    else:
        verdict = NOT_REPRODUCED
        alone = [lab for s, g, lab in off if not (has_mpc and off_pct("mpc", s, g) > tol)]
        reason = f"{ANN} off by more than {fmt_num(tol)} % where the MPC is not: " + ", ".join(alone)
    return row.verdict(
        verdict, measured=meas, reason=reason, numbers={"measured": 100 * w_ann, "mpc": 100 * w_mpc}
    )


def _steady_mean(traces, controller, scenario, t0, t1, window, fn):
    d = traces[(traces["controller"] == controller) & (traces["scenario"] == scenario)]
    d = d[(d["t_s"] >= max(t0, t1 - window) - 1e-12) & (d["t_s"] < t1 - 1e-12)]
    vals = fn(d)
    vals = vals[np.isfinite(vals)]
    return float(np.mean(vals)) if len(vals) else float("nan")


def c_reconnect(cx: Context) -> Claim:
    sc = "paper_load_disconnect"
    tol = cx.tol["current_rel"]
    crit = f"load current within ±{fmt_num(100 * tol, 0)} %"
    claim, src = "Current after the load is reconnected", "Sec. IV, Fig. 8"
    paper = f"{fmt_num(PAPER['reconnect_current_a'], 1, 'A')}"
    event = _load_event(
        cx,
        "reconnect",
        claim=claim,
        source=src,
        paper=paper,
        criterion=crit,
        sc=sc,
        pred=lambda a, b: math.isinf(a) and math.isfinite(b),
        what="load reconnection",
    )
    if isinstance(event, Claim):
        return event
    s, g = event
    t0, t1 = s.segment_start(g), s.segment_end(g)
    r = s.value_at("load_ohm", t0)
    i_out = _steady_mean(
        cx.art.traces, ANN, sc, t0, t1, cx.steady_window_s, lambda d: (d["vc_v"] / d["load_ohm"]).to_numpy()
    )
    i_l = _steady_mean(cx.art.traces, ANN, sc, t0, t1, cx.steady_window_s, lambda d: d["il_a"].to_numpy())
    target = PAPER["reconnect_current_a"]
    meas = f"load {fmt_num(i_out, 2, 'A')}, inductor {fmt_num(i_l, 2, 'A')} (mean, {fmt_ohm(r)})"
    implied = cx.ev.vref(sc, g) / r
    ok_out = np.isfinite(i_out) and abs(i_out - target) <= tol * target
    # The output current follows from the voltage alone; the inductor's must carry that power
    # (a controller that holds v with hundreds of amps in the inductor does not regulate).
    vin = float(cx.plant.get("vin_v", 70.0))
    eff = cx.ev.vref(sc, g) * i_out / (vin * i_l) if np.isfinite(i_l) and i_l > 0 else float("nan")
    if ok_out and not (np.isfinite(eff) and eff >= cx.tol["efficiency_min"]):
        return ClaimRow(
            key="reconnect",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit
            + f", inductor current carrying it (efficiency ≥ {fmt_num(100 * cx.tol['efficiency_min'], 0)} %)",
        ).verdict(
            NOT_REPRODUCED,
            measured=meas,
            reason=f"power balance off: output {fmt_num(i_out, 2, 'A')} at Vref from {fmt_num(i_l, 1, 'A')} in the inductor "
            f"(efficiency {fmt_num(100 * eff, 1)} %), so {ANN} does not regulate there",
            numbers={"measured": i_out},
        )
    if ok_out:
        return ClaimRow(key="reconnect", claim=claim, source=src, paper=paper, criterion=crit).verdict(
            REPRODUCED,
            measured=meas,
            reason=f"implied by regulation: any controller that holds Vref gives Vref/R = {fmt_num(implied, 2, 'A')} "
            f"here, so this tests only that {ANN} regulates after the reconnection",
            numbers={"measured": i_out},
        )
    note = _startup_note(cx, sc)
    return ClaimRow(key="reconnect", claim=claim, source=src, paper=paper, criterion=crit).verdict(
        DIFFERS,
        measured=meas,
        reason=f"Vref/R = {fmt_num(implied, 2, 'A')} at the output; the load current does not match"
        + (f"; {note}" if note else ""),
        numbers={"measured": i_out},
    )


def c_double(cx: Context) -> Claim:
    sc = "paper_load_double"

    def explain(g):
        ts = cx.ev.get(ANN, sc, g, "settling_final_s")
        return (
            f"the output moves in {fmt_num(1e3 * ts, 1, 'ms')} to {_resting_text(cx, ANN, sc, g)} at the doubled "
            "load and stays there; the offset is its own row"
        )

    return _transient_claim(
        cx,
        "double",
        claim="Voltage stable without distortion when the load doubles",
        src="Sec. IV, Fig. 9",
        paper="no distortion",
        sc=sc,
        pred=lambda a, b: b < a,
        what="load increase",
        explain=explain,
    )
