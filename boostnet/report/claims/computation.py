"""The computation claim: the network decides with fewer operations and in less C time than the
expert MPC (the cost stage, bench.json, and the long-horizon expert's decision cost)."""

from __future__ import annotations

import math

from boostnet.text import plural

from ..render import md_text
from .base import DIFFERS, NOT_MEASURED, NOT_REPRODUCED, REPRODUCED, Claim, ClaimRow, Context, fmt_num


def _num_or_none(x):
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def bench_decision_cost(bench, horizon: int) -> dict | None:
    """MPC (horizon N) vs ANN cost from ``bench.json`` (section ``decision_cost`` of ``make bench``):
    analytic operations and compiled-C time per decision, plus the side-by-side time ratios MPC/ANN."""
    dc = bench.get("decision_cost") if isinstance(bench, dict) else None
    if not isinstance(dc, dict):
        return None
    n, h = str(horizon), dc.get("hidden")
    by_h = (dc.get("ann_by_hidden") or {}).get(str(h)) or {}
    out = {
        "hidden": h,
        "ops_mpc": _num_or_none((dc.get("mpc_flops") or {}).get(n)),
        "ops_ann": _num_or_none(dc.get("ann_flops")),
        "c_mpc_us": _num_or_none((dc.get("mpc_c_us") or {}).get(n)),
        "c_ann_us": _num_or_none(by_h.get("c", dc.get("ann_c_us"))),
        "ratios": {
            k: _num_or_none(v.get("median"))
            for k, v in (dc.get(f"mpc_over_ann_time_ratio_at_N{n}") or {}).items()
            if isinstance(v, dict)
        },
        "crossover_ops": dc.get("crossover_horizon_flops"),
        "crossover_time": dc.get("crossover_horizon_time_by_impl") or {},
        "by_hidden": dc.get("ann_by_hidden") or {},
    }
    return out if out["c_mpc_us"] is not None and out["c_ann_us"] is not None else None


def embedded_cost_text(bench) -> str:
    """The emulated Cortex-M4 figures of ``bench.json`` (section ``embedded`` of ``make bench``): the
    network against each expert in instructions per decision and as a share of the period ("" if none)."""
    ec = bench.get("embedded_cost") if isinstance(bench, dict) else None
    if not isinstance(ec, dict):
        return ""
    ann = (ec.get("networks") or {}).get("ann_f32_tansig")
    if not isinstance(ann, dict):
        return ""
    clock = fmt_num(float(ec.get("clock_hz", 168e6)) / 1e6, 0)

    def part(label, d):
        i = d["instructions"]
        return (
            f"{label} {fmt_num(i['median'], 0)} (worst {fmt_num(i['worst'], 0)}, "
            f"{fmt_num(100 * i['period_share_worst'], 1)} % of {fmt_num(ec.get('period_us', 50), 0)} µs)"
        )

    bits = [part("float32 ANN", ann)]
    for key, label in (("expert_n1", "N = 1 expert"), ("expert_long", "long expert")):
        ex = ec.get(key)
        if isinstance(ex, dict):
            side = "cheaper" if ec.get(f"ann_f32_cheaper_than_{key}_target") else "dearer"
            host = ec.get(f"ann_f64_cheaper_than_{key}_host")
            host_txt = "" if host is None else f", on the host {'cheaper' if host else 'dearer'}"
            bits.append(f"{part(label, ex)}: the ANN is {side} on the target{host_txt}")
    return (
        f"on an emulated Cortex-M4 (instructions per decision, at {clock} MHz assuming one cycle per "
        "instruction): " + "; ".join(bits)
    )


def time_side(ann: dict, mpc: dict) -> int:
    """The C times' comparison with its tolerance, the samples' interquartile range: -1 the ANN is
    cheaper (its upper quartile below the MPC's lower one), +1 dearer (its lower quartile above the
    MPC's upper one), 0 a tie within the spread. Quartiles, not min-max: one sample slowed by other
    work on the machine must not decide."""
    if float(ann["q3"]) < float(mpc["q1"]):
        return -1
    if float(ann["q1"]) > float(mpc["q3"]):
        return 1
    return 0


def cost_verdict(cheaper_ops: bool, side: int) -> str:
    """The computation claim's rule on the cost stage's numbers: cheaper in operations and in C time
    (beyond the spread) reproduces it, dearer in both contradicts it, anything else differs."""
    if cheaper_ops and side < 0:
        return REPRODUCED
    if not cheaper_ops and side > 0:
        return NOT_REPRODUCED
    return DIFFERS


def _ns(d: dict) -> str:
    return f"{fmt_num(d['median'], 1)} [{fmt_num(d['q1'], 1)}–{fmt_num(d['q3'], 1)}] ns"


C_INPUTS = ("vref_v", "vc_v", "il_a")  # the C network's inputs (boostnet.decision_cost.C_FEATURES)


def _w_tanh(dc: dict):
    return next((n["w_tanh"] for n in (dc.get("networks") or {}).values() if "w_tanh" in n), "?")


def _computation_stage(cx: Context) -> Claim:
    """The configured expert against the trained BR network, from the cost stage
    (cost/decision_cost.json, part of make all): operations (analytic) and C time (measured here)."""
    claim, src, paper = "ANN has less computational burden than MPC", "abstract, Sec. V", "less"
    dc = cx.art.cost
    horizon = int((dc.get("expert") or {}).get("horizon", cx.expert.get("horizon", 1)))
    t = dc.get("decision_time") or {}
    reps = t.get("repeats", "?")
    crit = (
        f"ANN cheaper than the N = {horizon} MPC in operations (tanh = {md_text(_w_tanh(dc))} ops) and in C time "
        f"beyond the spread (the upper quartile of its {md_text(reps)} samples below the MPC's lower one); dearer in "
        "both: not reproduced"
    )
    ex, net = dc.get("expert") or {}, (dc.get("networks") or {}).get("br")
    ns = t.get("ns_per_decision") or {}
    row = ClaimRow(key="computation", claim=claim, source=src, paper=paper, criterion=crit)
    if not ex.get("measured") or net is None:
        why = ex.get("why") or "cost/decision_cost.json has no train/br network"
        return row.missing(md_text(why))
    h = md_text(net["hidden"])
    ops_txt = f"ops {fmt_num(ex['ops'], 0)} vs {fmt_num(net['ops'], 0)}"
    if "mpc" not in ns or "br" not in ns:
        why = t.get("error") or (
            f"the C network takes the inputs {', '.join(C_INPUTS)}; this one "
            f"{', '.join(map(md_text, net.get('features') or []))}"
        )
        meas = f"N = {horizon} MPC vs {h}-neuron ANN: {ops_txt}; no C time"
        return row.verdict(NOT_MEASURED, measured=meas, reason=f"C time not measured: {md_text(why)}")
    cheaper_ops = float(net["ops"]) < float(ex["ops"])
    side = time_side(ns["br"], ns["mpc"])
    m = t.get("machine") or {}
    where = (
        f"{md_text(m.get('cpu', '?'))}, {md_text(m.get('cores', '?'))} cores, load {md_text(m.get('load_before'))}; "
        f"{md_text(t.get('compiler', '?'))}"
    )
    meas = (
        f"N = {horizon} MPC vs {h}-neuron ANN: {ops_txt}; C {_ns(ns['mpc'])} vs {_ns(ns['br'])} per decision "
        f"(median [quartiles] of {md_text(reps)} samples)"
    )
    agree = dc.get("agreement") or {}
    bits = [
        "operations: "
        + ("the ANN is cheaper" if cheaper_ops else "the MPC is cheaper")
        + "; C time: "
        + {-1: "the ANN is cheaper", 1: "the MPC is cheaper", 0: "a tie within the spread"}[side]
    ]
    cross = net.get("crossover_horizon_ops")
    if cross is not None:
        bits.append(f"the ANN needs fewer operations than the MPC from N = {md_text(cross)}")
    w1 = (net.get("ops_by_tanh_weight") or {}).get("1")
    if w1 is not None:
        bits.append(f"with tanh = 1 op the ANN needs {fmt_num(w1, 0)}")
    if "mpc" in agree and "br" in agree:
        bits.append(
            f"the C code decides as the project's controllers at {fmt_num(100 * agree['mpc'], 1)} % (MPC) and "
            f"{fmt_num(100 * agree['br'], 1)} % (ANN) of the {md_text((dc.get('states') or {}).get('n', '?'))} "
            "test-split states"
        )
    bits.append(f"measured on {where}")
    emb = embedded_cost_text(cx.art.bench)
    if emb:
        bits.append(emb)
    return row.verdict(
        cost_verdict(cheaper_ops, side),
        measured=meas,
        reason="; ".join(bits),
        numbers={
            "measured": float(ex["ops"]) / float(net["ops"]),
            "time_ratio": float(ns["mpc"]["median"]) / float(ns["br"]["median"]),
        },
    )


def cheaper_verdict(cheaper_ops: bool, cheaper_c: bool) -> str:
    """The computation claim's rule: cheaper in operations and in C time; in one of them: differs."""
    if cheaper_ops and cheaper_c:
        return REPRODUCED
    return NOT_REPRODUCED if not (cheaper_ops or cheaper_c) else DIFFERS


def _computation_bench(cx: Context) -> Claim:
    """The N-step enumeration MPC of this pipeline against the ANN, from bench.json (make bench)."""
    claim, src, paper = "ANN has less computational burden than MPC", "abstract, Sec. V", "less"
    horizon = int(cx.expert.get("horizon", 1))
    crit = f"ANN cheaper than the N = {horizon} MPC in operations and in compiled time (bench.json)"
    br = cx.art.train.get("br") or {}
    b = bench_decision_cost(cx.art.bench, horizon)
    row = ClaimRow(key="computation", claim=claim, source=src, paper=paper, criterion=crit)
    if b is None:
        why = (
            "no cost/decision_cost.json (make cost; make all runs it)"
            if cx.art.bench is None
            else "no cost/decision_cost.json (make cost), and bench.json has no decision_cost section"
        )
        n_par, h = br.get("n_params"), br.get("hidden")
        ops = (
            (
                f"; per decision the {h}-neuron net needs ≈ {n_par} multiply-adds and {h} tanh, the N = {horizon} "
                f"MPC evaluates {plural(2**horizon, 'switch sequence')}"
            )
            if n_par
            else ""
        )
        emb = embedded_cost_text(cx.art.bench)
        return row.missing(why + ops + (f"; {emb}" if emb else ""))
    cheaper_ops = b["ops_ann"] is not None and b["ops_mpc"] is not None and b["ops_ann"] < b["ops_mpc"]
    cheaper_c = b["c_ann_us"] < b["c_mpc_us"]
    h = md_text(b["hidden"])
    meas = (
        f"N = {horizon} MPC vs {h}-neuron ANN: ops {fmt_num(b['ops_mpc'], 0)} vs {fmt_num(b['ops_ann'], 0)}, "
        f"C {fmt_num(1e3 * b['c_mpc_us'], 0)} vs {fmt_num(1e3 * b['c_ann_us'], 0)} ns"
    )
    if b["ratios"]:
        meas += "; time MPC/ANN " + ", ".join(
            f"{md_text(k)} ×{fmt_num(v, 2)}" for k, v in b["ratios"].items() if v is not None
        )
    verdict = cheaper_verdict(cheaper_ops, cheaper_c)
    bits = []
    if b["crossover_ops"] is not None:
        bits.append(f"the ANN is cheaper in operations from N = {md_text(b['crossover_ops'])}")
    c_cross = {k: v for k, v in b["crossover_time"].items() if "C" in k.split()}
    if c_cross:
        bits.append("in C time from N = " + ", ".join(md_text(v) for v in c_cross.values()))
    own = br.get("hidden")
    if own is not None and str(own) != str(h) and str(own) in b["by_hidden"]:
        bits.append(
            f"the trained {own}-neuron net: C {fmt_num(1e3 * b['by_hidden'][str(own)].get('c', float('nan')), 0)} ns"
        )
    if embedded_cost_text(cx.art.bench):
        bits.append(embedded_cost_text(cx.art.bench))
    return row.verdict(
        verdict, measured=meas, reason="; ".join(bits), numbers={"measured": b["c_mpc_us"] / b["c_ann_us"]}
    )


def _stale_cost(cx: Context, dc: dict) -> str | None:
    """Why decision_cost.json does not measure this folder's networks (None if it does)."""
    read = getattr(cx.art.inputs, "read_hashes", {}) or {}
    for model, net in (dc.get("networks") or {}).items():
        have = read.get(f"train/{model}/weights.npz")
        if have is None or net.get("weights_sha256") != have:
            return f"decision_cost.json measured another train/{model} (re-run python -m bench.expert_cost)"
    return None


def _computation_long(cx: Context) -> list[Claim]:
    """The imitating network against both experts, from decision_cost.json (make long)."""
    claim, src, paper = "ANN has less computational burden than MPC", "abstract, Sec. V", "less"
    crit = "ANN cheaper than the expert in operations and in C time (decision_cost.json)"
    crit_n1 = crit.replace("the expert", "the N = 1 current-reference expert")
    claim_n1 = claim + " (against the N = 1 current-reference expert)"
    dc = cx.art.decision_cost
    why = (
        None if isinstance(dc, dict) else "no decision_cost.json (make long runs python -m bench.expert_cost)"
    )
    why = why or _stale_cost(cx, dc)
    nets = (dc or {}).get("networks") or {}
    if why is None and "br" not in nets:
        why = "decision_cost.json has no train/br network"
    if why is not None:
        return [
            ClaimRow(key="computation", claim=claim, source=src, paper=paper, criterion=crit).missing(why),
            ClaimRow(
                key="computation_n1", claim=claim_n1, source=src, paper=paper, criterion=crit_n1
            ).missing(why),
        ]
    goal = float(cx.tol["computation_ratio_goal"])
    net, ex, n1 = nets["br"], dc["expert_long"], dc["expert_n1"]
    ann_ns, ann_ops, h = float(net["c_ns"]), float(net["ops"]), md_text(net["hidden"])

    def verdict(ops, ns):
        return cheaper_verdict(ann_ops < ops, ann_ns < ns)

    ratio = float(ex["c_bnb_ns"]) / ann_ns
    meas = (
        f"expert (span {fmt_num(ex['span_ms'], 2, 'ms')}, {md_text(ex['sequences'])} sequences): C branch and bound "
        f"{fmt_num(ex['c_bnb_ns'], 0)} ns ({fmt_num(ex['nodes_bnb'], 0)} nodes, ≈ {fmt_num(ex['ops_bnb'], 0)} ops), "
        f"full enumeration {fmt_num(ex['c_enumerate_ns'], 0)} ns, numpy batched {fmt_num(ex['numpy_batched_ns'], 0)} ns; "
        f"{h}-neuron ANN: C {fmt_num(ann_ns, 0)} ns, {fmt_num(ann_ops, 0)} ops"
    )
    reason = (
        f"the expert costs {fmt_num(ratio, 1)}× the network in C (goal ≥ {fmt_num(goal, 0)}×: "
        f"{'met' if ratio >= goal else 'not met'}); timings of one machine, median of repeats"
    )
    emb = embedded_cost_text(cx.art.bench)
    reason += f"; {emb}" if emb else ""
    ratio_n1 = float(n1["c_ns"]) / ann_ns
    meas_n1 = (
        f"N = 1 expert: C {fmt_num(n1['c_ns'], 1)} ns, {fmt_num(n1['ops'], 0)} ops; "
        f"{h}-neuron ANN: C {fmt_num(ann_ns, 0)} ns, {fmt_num(ann_ops, 0)} ops"
    )
    reason_n1 = (
        f"the N = 1 law is {fmt_num(1 / ratio_n1, 1)}× cheaper than the network: there is nothing to lighten"
        if ratio_n1 < 1
        else ""
    )
    return [
        ClaimRow(key="computation", claim=claim, source=src, paper=paper, criterion=crit).verdict(
            verdict(ex["ops_bnb"], ex["c_bnb_ns"]), measured=meas, reason=reason, numbers={"measured": ratio}
        ),
        ClaimRow(key="computation_n1", claim=claim_n1, source=src, paper=paper, criterion=crit_n1).verdict(
            verdict(n1["ops"], n1["c_ns"]), measured=meas_n1, reason=reason_n1, numbers={"measured": ratio_n1}
        ),
    ]


def c_computation(cx: Context) -> list[Claim]:
    """The long-horizon expert: decision_cost.json (make long); else the cost stage's measurement
    (make all), and without one bench.json's (make bench)."""
    if cx.expert.get("cost") == "voltage":
        return _computation_long(cx)
    if getattr(cx.art, "cost", None) is not None:
        return [_computation_stage(cx)]
    return [_computation_bench(cx)]
