"""Decision cost: the MPC at horizon N = 1..8 (2^N switch sequences) against the ANN that replaces it.

Tests the paper's claim that the ANN "has less computation" than the MPC, three ways:

* analytic operation counts (add, multiply, compare/select = 1 op each; tanh reported apart and
  weighted as ``W_TANH`` ops, sensitivity to that weight given),
* wall time per decision of the project's numpy controllers at batch 1 (what one converter pays
  in this code base; dominated by Python/numpy call overhead, not arithmetic), of Torch at batch 1,
  of the numpy controllers batched over B scenarios (cost per decision), of plain-Python scalar
  code, and of C compiled here with ``cc -O2`` (the closest to a microcontroller's cost: it
  measures arithmetic, not interpreter overhead),
* against the budget of one control period, 50 us at 20 kHz.

MPC as ``boostnet.controllers.mpc`` (current-reference cost, diode clamp in the prediction, ties to
OFF): per expansion of one predicted state into its two successors (as implemented)

    i_on = a_i i + Vin b_i (3)  v_on = a_v v (1)  i_off, v_off = P x + Vin e (10)
    clamp i_off < 0 (1 compare + 2 selects = 3)  i_ref = clip(K (Vref - v) + b, 0, Imax) (5)
    two stage costs (i_ref - i)^2 (4)  two accumulations (2)                 = 28 ops
    2^N - 1 expansions, then an argmin over 2^N costs (2^N - 1 compares): 29 (2^N - 1) ops.

ANN d -> h -> 1 as ``boostnet.network.forward``/``decide``: input scaling 3d, hidden
affine 2dh, h tanh, output 2h, output scaling 2, threshold 1.
"""

from __future__ import annotations

import argparse
import ctypes
import io as _io
import json
import math

import numpy as np

from boostnet.controllers import MPC
from boostnet.controllers.ann import ANNController
from boostnet.controllers.base import ControlContext
from boostnet.decision_cost import (  # noqa: F401 - the C and the counts live there (the cost stage's); re-exported
    C_FLAGS,
    C_SOURCE,
    MPC_EXPANSION,
    W_TANH,
    CLib,
    _gain,
    ann_ops,
    build_c,
    crossover,
    mpc_ops,
)
from boostnet.decision_cost import c_ann_args as _c_ann_args
from boostnet.plant import PlantParams

from . import load, per_call, ratio_stats, stats, table

BUDGET_US = 50.0  # one control period at 20 kHz
T_S = 50e-6
HORIZONS = tuple(range(1, 9))
HIDDEN = (5, 15, 30)
FEATURES = ["vref_v", "vc_v", "il_a"]
PLANT = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08)
R_LOAD, VIN = 20.0, 70.0
MPC_KW = dict(k=10.0, b=6.5, imax=40.0)


# ---------------------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------------------
def context(batch: int) -> ControlContext:
    p = PlantParams.broadcast(batch, PLANT["l_h"], PLANT["c_f"], PLANT["rl_ohm"])
    g = np.full(batch, 1.0 / R_LOAD)
    return ControlContext.at(p, g, np.full(batch, VIN), T_S)


def states(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return rng.uniform(85.0, 100.0, n), rng.uniform(0.0, 40.0, n), np.full(n, 95.0)


def network(hidden: int, seed: int = 0) -> dict:
    """Random weights in the common network format (timing does not depend on their values)."""
    rng = np.random.default_rng(seed)
    arrays = {
        "W1": rng.normal(0, 1, (hidden, 3)),
        "b1": rng.normal(0, 1, hidden),
        "W2": rng.normal(0, 1, hidden),
        "b2": np.float64(0.1),
        "x_min": np.array([90.0, 70.0, 0.0]),
        "x_max": np.array([100.0, 100.0, 40.0]),
        "y_gain": np.float64(0.5),
        "y_offset": np.float64(0.5),
        "threshold": np.float64(0.5),
    }
    try:
        from boostnet.network import as_arrays

        return as_arrays(arrays)
    except ImportError:  # pragma: no cover - the common format module not there yet
        return {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}


def maps_tuple(ctx: ControlContext) -> tuple:
    m = ctx.maps
    return tuple(float(x[0]) for x in (m.on_ai, m.on_bi, m.on_av, *m.off))


# ---------------------------------------------------------------------------------------------
# Plain-Python scalar implementations (same algorithm and tie order as the numpy controllers)
# ---------------------------------------------------------------------------------------------
def mpc_python(v, i, vref, vin, m, horizon, k=10.0, b=6.5, imax=40.0) -> int:
    a_i, b_i, a_v, p11, p12, p21, p22, e1, e2 = m
    si, sv, sc = [i], [v], [0.0]
    for _ in range(horizon):
        ni, nv, nc = [0.0] * (2 * len(si)), [0.0] * (2 * len(si)), [0.0] * (2 * len(si))
        M = len(si)
        for p in range(M):
            ii, vv, cc = si[p], sv[p], sc[p]
            i_on, v_on = a_i * ii + vin * b_i, a_v * vv
            i_off, v_off = p11 * ii + p12 * vv + vin * e1, p21 * ii + p22 * vv + vin * e2
            if i_off < 0.0:
                i_off, v_off = 0.0, v_on
            ir = k * (vref - vv) + b
            ir = 0.0 if ir < 0.0 else (imax if ir > imax else ir)
            ni[p], nv[p], nc[p] = i_off, v_off, cc + (ir - i_off) ** 2
            ni[p + M], nv[p + M], nc[p + M] = i_on, v_on, cc + (ir - i_on) ** 2
        si, sv, sc = ni, nv, nc
    best = min(range(len(sc)), key=sc.__getitem__)  # first minimum -> lowest index on ties
    return best % 2


def ann_python(arrays_list, vref, v, i) -> int:
    W1, b1, W2, b2, xmin, gain, yg, yo, thr = arrays_list
    x0 = (vref - xmin[0]) * gain[0] - 1.0
    x1 = (v - xmin[1]) * gain[1] - 1.0
    x2 = (i - xmin[2]) * gain[2] - 1.0
    z = b2
    for j in range(len(b1)):
        w = W1[j]
        z += W2[j] * math.tanh(w[0] * x0 + w[1] * x1 + w[2] * x2 + b1[j])
    return 1 if z * yg + yo >= thr else 0


def ann_lists(a: dict) -> tuple:
    return (
        a["W1"].tolist(),
        a["b1"].tolist(),
        a["W2"].tolist(),
        float(a["b2"]),
        a["x_min"].tolist(),
        _gain(a).tolist(),
        float(a["y_gain"]),
        float(a["y_offset"]),
        float(a["threshold"]),
    )


# ---------------------------------------------------------------------------------------------
# Torch batch 1
# ---------------------------------------------------------------------------------------------
def torch_decider(a: dict):
    import torch

    t = {k: torch.from_numpy(np.ascontiguousarray(np.asarray(v, dtype=np.float64))) for k, v in a.items()}
    gain = torch.from_numpy(_gain(a))
    W1T = t["W1"].T.contiguous()

    def decide(x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            xs = (torch.from_numpy(x) - t["x_min"]) * gain - 1.0
            z = torch.tanh(torch.addmm(t["b1"], xs, W1T)) @ t["W2"] + t["b2"]
            return ((z * t["y_gain"] + t["y_offset"]) >= t["threshold"]).numpy()

    return decide


# ---------------------------------------------------------------------------------------------
# The benchmark
# ---------------------------------------------------------------------------------------------
def run(quick: bool = False, repeats: int | None = None, figure_path=None) -> dict:
    """Everything on one thread (numpy BLAS and torch), like the C code and a controller's single core."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _run(quick, repeats, figure_path)


def _run(quick: bool, repeats: int | None, figure_path) -> dict:  # noqa: C901 (tools/complexity.txt)
    import torch

    before = load()
    reps = repeats or (2 if quick else 5)
    target = 0.01 if quick else 0.1
    horizons = HORIZONS[:3] if quick else HORIZONS
    hidden_all = (15,) if quick else HIDDEN
    batch = 100 if quick else 10_000
    n_states = 64
    ctx1, ctxb = context(1), context(batch)
    v, i, vref = states(n_states)
    vb, ib, vrefb = states(batch, seed=1)
    one = [(v[k : k + 1].copy(), i[k : k + 1].copy(), vref[k : k + 1].copy()) for k in range(n_states)]
    m = maps_tuple(ctx1)
    old_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    clib, cinfo = build_c()

    # -- correctness of the extra implementations against the project's controllers ---------------
    agree = {}
    vk, ik, vrefk = states(256, seed=2)
    for n in horizons:
        ref = MPC(horizon=n).decide(vk, ik, vrefk, context(256))
        py = np.array([mpc_python(vk[k], ik[k], vrefk[k], VIN, m, n) for k in range(256)])
        agree[f"mpc_python_N{n}"] = float(np.mean(py == ref))
        if clib is not None:
            mc = np.array(m)
            cd = np.array(
                [
                    clib.lib.mpc_decide(CLib.ptr(mc), VIN, vk[k], ik[k], vrefk[k], n, 10.0, 6.5, 40.0)
                    for k in range(256)
                ]
            )
            agree[f"mpc_c_N{n}"] = float(np.mean(cd == ref))

    # -- MPC --------------------------------------------------------------------------------------
    mpc_np, mpc_batched, mpc_py, mpc_c = {}, {}, {}, {}
    for n in horizons:
        ctl = MPC(horizon=n)
        mpc_np[n] = per_call(lambda a, b, c, ctl=ctl: ctl.decide(a, b, c, ctx1), one, target, reps)
        mpc_batched[n] = [
            t / batch for t in per_call(lambda ctl=ctl: ctl.decide(vb, ib, vrefb, ctxb), [()], target, reps)
        ]
        mpc_py[n] = per_call(
            lambda k, n=n: mpc_python(v[k], i[k], vref[k], VIN, m, n),
            [(k,) for k in range(n_states)],
            target,
            reps,
        )
        if clib is not None:
            mc, sink = np.array(m), ctypes.c_long()
            calls = max(1, int(2e6 / 2**n / n_states)) if not quick else 10
            mpc_c[n] = [
                clib.lib.time_mpc(
                    CLib.ptr(mc),
                    VIN,
                    CLib.ptr(v),
                    CLib.ptr(i),
                    CLib.ptr(vref),
                    n_states,
                    calls,
                    n,
                    10.0,
                    6.5,
                    40.0,
                    ctypes.byref(sink),
                )
                for _ in range(reps)
            ]

    # -- ANN --------------------------------------------------------------------------------------
    ann = {}
    for h in hidden_all:
        a = network(h)
        ctl = ANNController(a, FEATURES)
        tdec = torch_decider(a)
        lists = ann_lists(a)
        rows_x = [np.array([[vref[k], v[k], i[k]]]) for k in range(n_states)]
        X = np.column_stack([vrefk, vk, ik])
        ref = ctl.decide(vk, ik, vrefk, context(256))
        res = {
            "numpy_b1": per_call(lambda a_, b_, c_, ctl=ctl: ctl.decide(a_, b_, c_, ctx1), one, target, reps),
            "torch_b1": per_call(tdec, [(x,) for x in rows_x], target, reps),
            "numpy_batched": [
                t / batch
                for t in per_call(lambda ctl=ctl: ctl.decide(vb, ib, vrefb, ctxb), [()], target, reps)
            ],
            "python": per_call(
                lambda k, lists=lists: ann_python(lists, vref[k], v[k], i[k]),
                [(k,) for k in range(n_states)],
                target,
                reps,
            ),
        }
        agree[f"ann_torch_h{h}"] = float(
            np.mean(np.concatenate([tdec(X[k : k + 1]) for k in range(256)]) == ref)
        )
        agree[f"ann_python_h{h}"] = float(
            np.mean(np.array([ann_python(lists, *X[k]) for k in range(256)]) == ref)
        )
        if clib is not None:
            args, keep = _c_ann_args(a)
            sink = ctypes.c_long()
            calls = 10 if quick else 2000
            res["c"] = [
                clib.lib.time_ann(
                    *args, CLib.ptr(v), CLib.ptr(i), CLib.ptr(vref), n_states, calls, ctypes.byref(sink)
                )
                for _ in range(reps)
            ]
            cd = np.array([clib.lib.ann_decide(*args, *X[k]) for k in range(256)])
            agree[f"ann_c_h{h}"] = float(np.mean(cd == ref))
        ann[h] = res
    torch.set_num_threads(old_threads)

    # -- tables -----------------------------------------------------------------------------------
    us = lambda xs: stats(xs, "us", 1e6)  # noqa: E731
    impls = [
        ("numpy batch 1", mpc_np, "numpy_b1"),
        ("torch batch 1", None, "torch_b1"),
        (f"numpy batched (B={batch}), per decision", mpc_batched, "numpy_batched"),
        ("plain Python scalar", mpc_py, "python"),
    ]
    if clib is not None:
        impls.append(("C -O2 scalar", mpc_c, "c"))
    h0 = 15
    rows = []
    for n in horizons:
        row = [f"MPC N={n}", 2**n, mpc_ops(n)]
        for _, d, _ in impls:
            row.append(us(d[n]) if d is not None else None)
        row.append(bool(np.median(mpc_np[n]) * 1e6 <= BUDGET_US))
        rows.append(row)
    for h in hidden_all:
        row = [f"ANN 3-{h}-1", None, ann_ops(h)]
        for _, _, key in impls:
            row.append(us(ann[h][key]) if key in ann[h] else None)
        row.append(bool(np.median(ann[h]["numpy_b1"]) * 1e6 <= BUDGET_US))
        rows.append(row)

    med = lambda xs: float(np.median(xs)) * 1e6  # noqa: E731
    mpc_flops = {n: mpc_ops(n) for n in horizons}
    time_by_impl = {}
    for label, d, key in impls:
        if d is None or h0 not in ann or key not in ann[h0]:
            continue
        time_by_impl[label] = crossover({n: med(d[n]) for n in horizons}, med(ann[h0][key]))
    ratio_n1 = {
        label: ratio_stats(d[1], ann[h0][key])
        for label, d, key in impls
        if d is not None and h0 in ann and key in ann[h0]
    }
    summary = {
        "budget_us": BUDGET_US,
        "hidden": h0,
        "mpc_us": {n: med(mpc_np[n]) for n in horizons},
        "mpc_us_stats": {n: us(mpc_np[n]) for n in horizons},
        "mpc_batched_us_per_decision": {n: med(mpc_batched[n]) for n in horizons},
        "mpc_python_us": {n: med(mpc_py[n]) for n in horizons},
        "mpc_c_us": {n: med(mpc_c[n]) for n in mpc_c},
        "ann_numpy_us": med(ann[h0]["numpy_b1"]),
        "ann_torch_us": med(ann[h0]["torch_b1"]),
        "ann_numpy_batched_us_per_decision": med(ann[h0]["numpy_batched"]),
        "ann_python_us": med(ann[h0]["python"]),
        "ann_c_us": med(ann[h0]["c"]) if "c" in ann[h0] else None,
        "ann_by_hidden": {h: {k: med(x) for k, x in ann[h].items()} for h in hidden_all},
        "ann_flops": ann_ops(h0),
        "ann_flops_tanh_weight": W_TANH,
        "ann_flops_by_tanh_weight": {w: ann_ops(h0, w_tanh=w) for w in (1, 10, 20)},
        "ann_tanh_per_decision": h0,
        "mpc_flops": mpc_flops,
        "mpc_flops_per_expansion": MPC_EXPANSION,
        "crossover_horizon_flops": crossover(mpc_flops, ann_ops(h0)),
        "crossover_horizon_flops_by_tanh_weight": {
            w: crossover(mpc_flops, ann_ops(h0, w_tanh=w)) for w in (1, 10, 20)
        },
        "crossover_horizon_time": time_by_impl.get("numpy batch 1"),
        "crossover_horizon_time_by_impl": time_by_impl,
        "mpc_over_ann_time_ratio_at_N1": ratio_n1,
        "ann_cheaper_than_mpc_N1_flops": bool(ann_ops(h0) < mpc_ops(1)),
        "ann_cheaper_than_mpc_N1_time_numpy": bool(med(ann[h0]["numpy_b1"]) < med(mpc_np[1])),
        "ann_cheaper_than_mpc_N1_time_c": (
            bool(med(ann[h0]["c"]) < med(mpc_c[1])) if "c" in ann[h0] else None
        ),
        "max_horizon_within_budget_numpy": max(
            [n for n in horizons if med(mpc_np[n]) <= BUDGET_US], default=None
        ),
        "c_compiler": cinfo,
        "agreement_with_project_controllers": agree,
        "torch_threads": 1,
    }

    # The verdict follows the measured comparisons (either way), not a fixed sentence.
    def side(ann_cheaper: bool) -> str:
        return "the ANN is cheaper than the MPC" if ann_cheaper else "the MPC is cheaper than the ANN"

    verdict = (
        f"at the paper's horizon N = 1, in operations {side(summary['ann_cheaper_than_mpc_N1_flops'])} "
        f"(3-{h0}-1 ANN {ann_ops(h0):.0f} vs MPC {mpc_ops(1)}, tanh = {W_TANH} ops)"
    )
    if summary["ann_cheaper_than_mpc_N1_time_c"] is not None:
        verdict += (
            f"; in compiled C {side(summary['ann_cheaper_than_mpc_N1_time_c'])} "
            f"(ANN {med(ann[h0]['c']) * 1e3:.0f} vs MPC {med(mpc_c[1]) * 1e3:.0f} ns)"
        )
    summary["verdict"] = verdict + (
        f"; the ANN needs fewer operations from N = {summary['crossover_horizon_flops']}"
        if summary["crossover_horizon_flops"]
        else ""
    )
    note = (
        f"Median [min-max] of {reps} repeats, microseconds per decision (batched: wall time / B). Ops: add, "
        "mul, "
        f"compare/select = 1; MPC {mpc_ops(1)} (2^N - 1) ops as implemented (N=1: two affine predictions, a "
        "clamp, a "
        f"clipped reference, two squares); ANN 3d + 2dh + 2h + 3 ops + h tanh, tanh charged {W_TANH} ops "
        "(crossover "
        f"by tanh weight 1/10/20: {summary['crossover_horizon_flops_by_tanh_weight']}). What limits it: at "
        "batch 1 "
        "numpy and torch times are interpreter and dispatch overhead (~1 us per numpy call, ~25 calls per "
        "MPC "
        "step), not arithmetic; the C column (cc -O2, no -ffast-math, libm tanh) measures arithmetic and is "
        "the "
        "closest to an embedded controller. The MPC also needs the load and Vin to update its one-period "
        "maps "
        "(done at load changes, not counted); the 3-input ANN needs neither. Budget: 50 us per period at 20 "
        "kHz."
    )
    cols = (
        ["controller", "sequences", "ops (analytic)"]
        + [f"{label} (us)" for label, _, _ in impls]
        + ["numpy b1 within 50 us"]
    )
    fig = None
    if figure_path is not None:
        fig = str(figure_path)
        _figure(figure_path, horizons, impls, ann, h0, batch)
    return table(
        "decision",
        "Decision cost: MPC horizon N vs ANN (us per decision, analytic ops)",
        cols,
        rows,
        note,
        targets={"budget_us": BUDGET_US, "claim": "ANN has less computation than MPC"},
        summary=summary,
        load_before=before,
        extra={"figure": fig},
    )


def _figure(path, horizons, impls, ann, h0, batch) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from boostnet import artifact_io

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 6.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for c, (label, d, key) in zip(colors, impls):
        if d is not None:
            ax.plot(horizons, [np.median(d[n]) * 1e6 for n in horizons], "o-", color=c, label=f"MPC, {label}")
        if key in ann[h0]:
            ax.axhline(np.median(ann[h0][key]) * 1e6, color=c, ls="--", lw=1, label=f"ANN 3-{h0}-1, {label}")
    ax.axhline(BUDGET_US, color="k", lw=2, label="budget: 50 us (20 kHz)")
    ax.set_yscale("log")
    ax.set_xlabel("MPC horizon N (2^N sequences)")
    ax.set_ylabel("time per decision (us)")
    ax.set_title("measured")
    ax.legend(fontsize=6.5, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    bx.plot(horizons, [mpc_ops(n) for n in horizons], "o-", color="k", label="MPC: 29 (2^N - 1)")
    for c, h in zip(colors, sorted(ann)):
        bx.axhline(ann_ops(h), color=c, ls="--", label=f"ANN 3-{h}-1 (tanh = {W_TANH} ops)")
        bx.axhline(ann_ops(h, w_tanh=1), color=c, ls=":", lw=1, label=f"ANN 3-{h}-1 (tanh = 1 op)")
    bx.set_yscale("log")
    bx.set_xlabel("MPC horizon N")
    bx.set_ylabel("arithmetic operations per decision")
    bx.set_title("analytic")
    bx.legend(fontsize=6.5, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    artifact_io.write_bytes(buf.getvalue(), path)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--figure", default=None)
    args = ap.parse_args()
    print(json.dumps(run(args.quick, figure_path=args.figure)["summary"], indent=1, default=str))
