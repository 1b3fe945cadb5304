"""Claims on the closed loop: the settling time, the comparison with PI control, "performs like
the MPC" and the constant switching frequency (Sec. IV, Figs. 7 and 9)."""

from __future__ import annotations

import math

import numpy as np

from boostnet import imitation
from boostnet.text import plural

from ..render import md_text
from ..view import PAPER_SCENARIOS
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
    left_out_lines,
    shipped_scenarios,
)


def c_settle(cx: Context) -> Claim:
    sc = "paper_normal"
    tol = cx.tol["settle_ms"]
    crit = f"|t − {fmt_num(PAPER['settle_ms'], 0)} ms| ≤ {fmt_num(tol, 0)} ms ({fmt_num(100 * cx.band, 0)} % band)"
    claim, src = f"Reaches Vref in ≈ {fmt_num(PAPER['settle_ms'], 0)} ms at start-up", "Sec. IV, Fig. 7"
    paper = f"≈ {fmt_num(PAPER['settle_ms'], 0)} ms"
    row = ClaimRow(key="settle", claim=claim, source=src, paper=paper, criterion=crit)
    if not cx.ev.has(ANN, sc):
        return row.missing(f"{ANN} was not evaluated on {sc}")
    if cx.ev.foreign(sc):
        return row.missing(cx.ev.foreign(sc))
    t = 1e3 * cx.ev.get(ANN, sc, 0, "settling_time_s")
    t_mpc = 1e3 * cx.ev.get("mpc", sc, 0, "settling_time_s")
    rise = 1e3 * cx.ev.get(ANN, sc, 0, "rise_time_s")

    def ms(x):
        return f"{fmt_num(x)} ms" if np.isfinite(x) else "never settles"

    meas = f"{ms(t)} ({ANN}); MPC {ms(t_mpc)}; 10–90 % rise " + (
        f"{fmt_num(rise)} ms" if np.isfinite(rise) else "n/a"
    )
    if not np.isfinite(t):
        return row.verdict(NOT_REPRODUCED, measured=meas, reason="never settles", numbers={"measured": t})
    if abs(t - PAPER["settle_ms"]) <= tol:
        return row.verdict(REPRODUCED, measured=meas, reason="", numbers={"measured": t})
    s = cx.ev.scenario[sc]
    v0 = float((s.d.get("initial") or {}).get("vc_v", s.value_at("vin_v", 0.0)))
    vref, vin = s.value_at("vref_v", 0.0), s.value_at("vin_v", 0.0)
    energy = 0.5 * float(cx.plant["c_f"]) * (vref**2 - v0**2)
    power = energy / (1e-3 * PAPER["settle_ms"])
    reason = (
        f"charging C = {fmt_num(1e3 * float(cx.plant['c_f']), 0)} mF from {fmt_num(v0, 0)} to {fmt_num(vref, 0)} V stores "
        f"{fmt_num(energy, 0)} J: in {fmt_num(PAPER['settle_ms'], 0)} ms that is {fmt_num(power / 1e3)} kW, "
        f"≈ {fmt_num(power / vin, 0)} A from {fmt_num(vin, 0)} V"
    )
    if cx.expert.get("cost") == "current_reference" and "i_max_a" in cx.expert:
        reason += f"; the expert limits its current reference to {fmt_num(float(cx.expert['i_max_a']), 0)} A"
    reason = f"{fmt_num(t / PAPER['settle_ms'])} × the paper's time; " + reason
    return row.verdict(NOT_REPRODUCED, measured=meas, reason=reason, numbers={"measured": t})


def c_pi_overshoot(cx: Context, pi: str) -> Claim:
    sc = "paper_load_double"
    m = cx.tol["overshoot_margin_pt"]
    crit = f"PI overshoot ≥ ANN overshoot + {fmt_num(m)} pt, and PI regulates"
    claim = f"PI overshoots in voltage and current ({md_text(pi)})"
    src, paper = "Sec. IV, Fig. 9", "PI overshoots, ANN does not"
    row = ClaimRow(key=f"pi_overshoot_{pi}", claim=claim, source=src, paper=paper, criterion=crit)
    if not (cx.ev.has(ANN, sc) and cx.ev.has(pi, sc)):
        return row.missing(f"{ANN} or {md_text(pi)} was not evaluated on {sc}")
    if cx.ev.foreign(sc):
        return row.missing(cx.ev.foreign(sc))
    os_pi, os_ann = (cx.ev.max_over_segments(c, sc, "overshoot_pct") for c in (pi, ANN))
    il_pi, il_ann = (cx.ev.max_over_segments(c, sc, "peak_il_a") for c in (pi, ANN))
    vref = cx.ev.vref(sc, 0)
    meas = (
        f"{md_text(pi)} {fmt_num(os_pi)} % (peak {fmt_num(vref * (1 + os_pi / 100), 1, 'V')}, {fmt_num(il_pi, 0, 'A')}); "
        f"{ANN} {fmt_num(os_ann, 2)} % ({fmt_num(il_ann, 0, 'A')})"
    )
    last = cx.ev.segments(sc)[-1] if cx.ev.segments(sc) else 0
    settles = np.isfinite(cx.ev.get(pi, sc, last, "settling_time_s")) and not cx.ev.diverged(pi, sc)
    nums = {"measured": os_pi}
    if not (np.isfinite(os_pi) and np.isfinite(os_ann) and os_pi >= os_ann + m):
        return row.verdict(
            NOT_REPRODUCED,
            measured=meas,
            reason="; ".join(
                x
                for x in (
                    "the PI does not overshoot more than the ANN",
                    fragile_note(cx, os_pi - os_ann - m, m, "pt"),
                )
                if x
            ),
            numbers=nums,
        )
    if settles:
        note = fragile_note(cx, os_pi - os_ann - m, m, "pt")
        origin = f"margin {fmt_num(m)} pt: half the ±2 % band (Fig. 9 is not in the source to read a resolution from)"
        return row.verdict(
            REPRODUCED, measured=meas, reason="; ".join(x for x in (note, origin) if x), numbers=nums
        )
    why = (
        "diverges"
        if cx.ev.diverged(pi, sc)
        else (
            f"never settles (steady-state error {fmt_num(cx.ev.get(pi, sc, last, 'steady_state_error_v'), 1, 'V')} at the end)"
        )
    )
    return row.verdict(
        DIFFERS,
        measured=meas,
        reason=f"it overshoots, but does not regulate this plant: it {why}",
        numbers=nums,
    )


def c_better_than_pi(cx: Context, pis: list[str]) -> Claim:
    claim, src, paper = "ANN performs better than PI under the load tests", "abstract, Sec. IV", "ANN better"
    crit = "lower IAE than every PI on every paper scenario"
    scs, foreign = shipped_scenarios(cx, [s for s in PAPER_SCENARIOS if cx.ev.has(ANN, s)])
    pairs = [(p, s) for p in pis for s in scs if cx.ev.has(p, s)]
    row = ClaimRow(key="better_than_pi", claim=claim, source=src, paper=paper, criterion=crit)
    if not pairs:
        why = "; ".join(foreign) or f"no PI controller evaluated beside {ANN}"
        return row.missing(why)
    worse, parts = [], []
    for p, s in pairs:
        a, b = cx.ev.sum_over_segments(ANN, s, "iae_vs"), cx.ev.sum_over_segments(p, s, "iae_vs")
        if not (np.isfinite(a) and (not np.isfinite(b) or a < b)):
            worse.append(f"{md_text(p)} on {s}")
    for p in pis:
        vals = [cx.ev.sum_over_segments(p, s, "iae_vs") for s in scs if cx.ev.has(p, s)]
        if vals:
            parts.append(
                f"{md_text(p)} {fmt_num(float(np.max(vals)), 2)}"
            )  # np.max: a NaN (diverged) shows, in any order
    ann = float(np.max([cx.ev.sum_over_segments(ANN, s, "iae_vs") for s in scs]))
    meas = f"worst IAE: {ANN} {fmt_num(ann, 2)} V·s; " + ", ".join(parts) + " V·s"
    ok = not worse
    return row.verdict(
        REPRODUCED if ok else NOT_REPRODUCED,
        measured=meas,
        reason="; ".join(([] if ok else ["PI better: " + ", ".join(worse)]) + left_out_lines(foreign)),
        numbers={"measured": ann},
    )


def c_like_mpc(cx: Context) -> Claim:
    """Judged in closed loop (boostnet.imitation): the ANN's metrics within the margins of the
    expert's on every segment of the paper's scenarios, which the network was not selected on.
    Decision agreement is reported beside it as a diagnostic, never as the verdict."""
    claim, src, paper = "ANN performs like the MPC it imitates", "Sec. V", "similar"
    m = imitation.Margins.of(cx.margins or {})
    crit = "closed-loop metrics within the margins of the MPC's on every segment of the paper's scenarios"
    scs, foreign = shipped_scenarios(
        cx, [s for s in PAPER_SCENARIOS if cx.ev.has(ANN, s) and cx.ev.has("mpc", s)]
    )
    row = ClaimRow(key="like_mpc", claim=claim, source=src, paper=paper, criterion=crit)
    if not scs:
        why = "; ".join(foreign) or f"{ANN} and mpc not both evaluated"
        return row.missing(why)
    met = cx.art.metrics[cx.art.metrics["scenario"].isin(scs)]
    cand = met[met["controller"] == ANN].assign(candidate=0)
    checks = imitation.compare(cand, met[met["controller"] == "mpc"], m)

    def weighted(metric):  # a per-segment diagnostic, averaged over the paper scenarios by duration
        num = den = 0.0
        for s in scs:
            sc = cx.ev.scenario[s]
            for g in cx.ev.segments(s):
                a = cx.ev.get(ANN, s, g, metric)
                w = sc.segment_end(g) - sc.segment_start(g)
                if np.isfinite(a) and np.isfinite(w):
                    num, den = num + a * w, den + w
        return num / den if den else float("nan")

    agree, gap = weighted("mpc_agreement"), weighted("cost_gap_rel")
    bad = checks[~checks["ok"]]
    fails = [
        f"{r.check} on {r.scenario} seg {int(r.segment)} ({fmt_num(r.value, 3)} vs {fmt_num(r.expert, 3)})"
        for r in bad.itertuples()
    ]
    worst = float(checks["use"].max()) if len(checks) else float("nan")
    ok = bool(len(checks)) and bad.empty
    meas = (
        f"{len(bad)} of {plural(len(checks), 'check')} outside the margins (worst margin use {fmt_num(worst, 2)}); "
        f"decision agreement {fmt_num(100 * agree, 2)} % (a diagnostic)"
        + (f"; the expert's cost gap {fmt_num(100 * gap, 3)} % of its own cost" if np.isfinite(gap) else "")
    )
    reason = "; ".join(
        ([("; ".join(fails[:3]) + (" …" if len(fails) > 3 else ""))] if fails else [])
        + left_out_lines(foreign)
        + [f"margins: {m.describe()}"]
    )
    return row.verdict(
        REPRODUCED if ok else NOT_REPRODUCED,
        measured=meas,
        reason=reason,
        numbers={
            "measured": worst,
            "agreement_pct": 100 * agree if np.isfinite(agree) else float("nan"),
            "cost_gap_pct": 100 * gap if np.isfinite(gap) else float("nan"),
        },
    )


def _fsw(cx: Context, c: str) -> tuple[list[tuple[float, str]], int]:
    """Steady-state switching frequencies of ``c`` where it regulates: loaded segments of nominal-plant
    scenarios with |steady-state error| within the settling band. Returns ([(f, 'scenario/seg')], n_skipped)."""
    vals, skipped = [], 0
    for s in cx.ev.scenarios:
        sc = cx.ev.scenario[s]
        if not sc.nominal or not cx.ev.has(c, s) or cx.ev.diverged(c, s) or cx.ev.foreign(s):
            continue
        for g in cx.ev.segments(s):
            r = sc.value_at("load_ohm", sc.segment_end(g) - 1e-9)
            v = cx.ev.get(c, s, g, "switching_freq_hz")
            e = cx.ev.get(c, s, g, "steady_state_error_v")
            if not (math.isfinite(r) and np.isfinite(v)):
                continue
            if not (np.isfinite(e) and abs(e) <= cx.band * abs(cx.ev.vref(s, g))):
                skipped += 1
                continue
            vals.append((float(v), f"{md_text(s)} seg {g}"))
    return vals, skipped


def c_fsw(cx: Context) -> Claim:
    claim, src, paper = "ANN switches at a constant frequency (unlike the MPC)", "Sec. V", "constant"
    tol = cx.tol["fsw_spread_rel"]
    crit = (
        f"(max − min) / max ≤ {fmt_num(100 * tol, 0)} % over the loaded segments of the nominal-plant scenarios "
        f"where it regulates (|steady-state error| ≤ {fmt_num(100 * cx.band, 0)} % of Vref)"
    )
    vals, skipped = _fsw(cx, ANN)
    foreign = shipped_scenarios(cx, [s for s in cx.ev.scenarios if cx.ev.has(ANN, s)])[1]
    if not vals:
        why = f"no regulating loaded segment of {ANN} recorded on a shipped scenario"
        return ClaimRow(key="fsw", claim=claim, source=src, paper=paper, criterion=crit).missing(
            "; ".join([why] + left_out_lines(foreign))
        )
    lo, hi = min(vals), max(vals)
    spread = (hi[0] - lo[0]) / hi[0] if hi[0] > 0 else 0.0
    mv, _ = _fsw(cx, "mpc")
    mspread = float("nan")
    if mv:
        mspread = (max(mv)[0] - min(mv)[0]) / max(mv)[0] if max(mv)[0] > 0 else 0.0
    mpc = (
        f"; MPC {fmt_num(min(mv)[0] / 1e3, 2)}–{fmt_num(max(mv)[0] / 1e3, 2)} kHz (spread {fmt_num(100 * mspread)} %, "
        f"{plural(len(mv), 'segment')})"
        if mv
        else ""
    )
    meas = f"{fmt_num(lo[0] / 1e3, 2)}–{fmt_num(hi[0] / 1e3, 2)} kHz (spread {fmt_num(100 * spread)} %, {plural(len(vals), 'segment')}){mpc}"
    # two halves, a verdict on each: the ANN's frequency is constant; the MPC's is not ("unlike")
    first = spread <= tol and hi[0] > 0
    second = bool(mv) and mspread > tol
    halves = [
        f"first half (ANN constant): {'holds' if first else 'fails'}"
        + (
            ""
            if first
            else f", min at {lo[1]}, max at {hi[1]}: the network imitates a variable-frequency FCS-MPC"
        ),
        "second half (unlike the MPC): "
        + (
            "not measured (no MPC run)"
            if not mv
            else (
                "holds"
                if second
                else f"fails, the MPC's spread is {fmt_num(100 * mspread)} % ≤ {fmt_num(100 * tol, 0)} % too"
            )
        ),
    ]
    if first and second:
        verdict = REPRODUCED
    elif first and not mv:
        verdict = DIFFERS
    else:
        verdict = NOT_REPRODUCED
    if skipped:
        halves.append(f"{plural(skipped, 'segment')} left out where {ANN} does not regulate")
    reason = "; ".join(halves + left_out_lines(foreign))
    return ClaimRow(
        key="fsw",
        claim=claim,
        source=src,
        paper=paper,
        criterion=crit + f"; and the MPC's spread > {fmt_num(100 * tol, 0)} % (unlike the MPC)",
    ).verdict(verdict, measured=meas, reason=reason, numbers={"measured": 100 * spread, "mpc": 100 * mspread})
