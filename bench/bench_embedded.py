"""The decision cost on an emulated Cortex-M4 (``make embedded``; section ``embedded`` of ``make bench``).

    python -m bench.bench_embedded [--states 200] [--long-states 200] [--ci] [--data-dir data] [--out F]

Built by ``boostnet.export.embedded`` for ``-mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16``
(a single-precision FPU: double arithmetic is newlib's soft float), run on QEMU's ``mps2-an386``:

* the exported network, the C source ``make export`` writes (``c_export.generate``), in float64
  and float32, with MATLAB's tansig (libm tanh) and with the export's cheaper ``rational``
  activation; the network is ``<data-dir>/train/br`` when there is one, else the hand-built
  ``synthetic.law_network(15)``;
* the N = 1 current-reference expert, the C of ``bench.bench_decision`` (``mpc_decide``);
* the long-horizon expert's C branch and bound, ``mpc_long.c`` unchanged, float64 (not ``--ci``).

The states are replayed from closed loops of the expert on the paper scenarios (``scale=ci``,
evenly spaced samples of the concatenated traces). Per controller: instructions per decision
(median, worst) -- counted from the exec log (exact), for the long expert with ``-icount
shift=0`` and SysTick (+-40 instructions) --, the time at 168 MHz and its share of the 50 us
period *assuming one cycle per instruction*, the ELF sizes, the host C ns of the same code
(measured in this run), and the decisions against the host's: equal (float64), or the flips with
their states and margins (float32, rational).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from boostnet.export import embedded as E

from . import load, table

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("paper_normal", "paper_load_double", "paper_load_disconnect")
FEATURES = ["vref_v", "vc_v", "il_a"]
HOST_REPS = 2000


# ---------------------------------------------------------------------------------------------
# Replayed states
# ---------------------------------------------------------------------------------------------
def replay(n: int, expert: str = "mpc", scenarios=SCENARIOS) -> dict:
    """``n`` states evenly spaced over the expert's closed loops on ``scenarios`` (scale=ci)."""
    from boostnet import trial

    over = ["scale=ci"] + ([f"expert={expert}"] if expert != "mpc" else [])
    parts, st = [], None
    for sc in scenarios:
        tr = trial.run("mpc", sc, *over)
        st = tr.settings
        vin = np.unique(tr.scenario.vin_v.value)
        if vin.size != 1:
            raise ValueError(f"{sc}: Vin changes; the replay takes it constant")
        t = tr.traces.dropna(subset=["vc_v", "il_a"])
        parts.append((t, float(vin[0])))
    vc = np.concatenate([t.vc_v.to_numpy() for t, _ in parts])
    il = np.concatenate([t.il_a.to_numpy() for t, _ in parts])
    vref = np.concatenate([t.vref_v.to_numpy() for t, _ in parts])
    ohm = np.concatenate([t.load_ohm.to_numpy() for t, _ in parts])
    vin = np.concatenate([np.full(len(t), v) for t, v in parts])
    idx = np.unique(np.linspace(0, vc.size - 1, n).round().astype(np.int64))
    g = np.where(np.isfinite(ohm[idx]), 1.0 / ohm[idx], 0.0)
    pl = st.plant
    return {
        "vc_v": vc[idx],
        "il_a": il[idx],
        "vref_v": vref[idx],
        "g_s": g,
        "vin_v": vin[idx],
        "model": {"l_h": pl.l_h, "c_f": pl.c_f, "rl_ohm": pl.rl_ohm},
        "t_s": 1.0 / pl.fs_hz,
        "expert": asdict(st.expert),
        "source": f"expert {expert} closed loop on {', '.join(scenarios)} (scale=ci), {idx.size} of {vc.size} samples",
    }


def context(s: dict):
    from boostnet.controllers.base import ControlContext
    from boostnet.plant import PlantParams

    m, b = s["model"], s["vc_v"].size
    return ControlContext.at(
        PlantParams.broadcast(b, m["l_h"], m["c_f"], m["rl_ohm"]), s["g_s"], s["vin_v"], s["t_s"]
    )


def network(data_dir: Path | None):
    from boostnet.export import synthetic
    from boostnet.network import load_network

    d = Path(data_dir) / "train" / "br" if data_dir else None
    if d is not None and (d / "model.json").is_file():
        arrays, meta = load_network(d)
        return arrays, list(meta["features"]), str(d)
    return synthetic.law_network(15), list(FEATURES), "boostnet.export.synthetic.law_network(15)"


# ---------------------------------------------------------------------------------------------
# Host references and timings (the same C code, compiled here)
# ---------------------------------------------------------------------------------------------
def host_network(arrays, features, X, *, float32: bool, activation: str, reps: int):
    """(decisions, scores, ns per decision) of the exported C compiled here (cc -O2)."""
    from boostnet.export.c_export import generate
    from boostnet.export.ctypes_controller import CompiledANN

    with tempfile.TemporaryDirectory(prefix="bench_embedded_") as d:
        src, hdr = generate(arrays, features, activation=activation)
        (Path(d) / "boostnet_ann.c").write_text(src)
        (Path(d) / "boostnet_ann.h").write_text(hdr)
        lib = CompiledANN.build(d, len(features), float32=float32)
    cols = [np.ascontiguousarray(X[:, j]) for j in range(X.shape[1])]
    out = np.empty(X.shape[0], dtype=np.intc)
    dec = lib.decide_columns(cols).astype(np.int64)
    score = lib.score_batch(X)
    t0 = time.perf_counter()
    for _ in range(reps):
        lib.decide_columns(cols, out)
    ns = (time.perf_counter() - t0) / (reps * X.shape[0]) * 1e9
    return dec, np.asarray(score, dtype=np.float64), ns


def n1_maps(ctx) -> np.ndarray:
    m = ctx.maps
    cols = [m.on_ai, m.on_bi, m.on_av, *m.off]
    return np.column_stack([np.broadcast_to(np.asarray(c, dtype=np.float64), (ctx.batch,)) for c in cols])


def host_n1(s: dict, ctx, reps: int):
    """(numpy MPC N = 1 decisions, host C decisions, C ns per decision)."""
    from boostnet.controllers import MPC

    from . import bench_decision as bd

    e = s["expert"]
    kw = dict(k=e["k_a_per_v"], b=e["i_bias_a"], imax=e["i_max_a"])
    ref = MPC(horizon=1, k_a_per_v=kw["k"], i_bias_a=kw["b"], i_max_a=kw["imax"]).decide(
        s["vc_v"], s["il_a"], s["vref_v"], ctx
    )
    lib, _ = bd.build_c()
    if lib is None:
        return ref.astype(np.int64), None, None
    M = np.ascontiguousarray(n1_maps(ctx))
    hc = np.array(
        [
            lib.lib.mpc_decide(
                bd.CLib.ptr(M[k]),
                s["vin_v"][k],
                s["vc_v"][k],
                s["il_a"][k],
                s["vref_v"][k],
                1,
                kw["k"],
                kw["b"],
                kw["imax"],
            )
            for k in range(M.shape[0])
        ]
    )
    sink = ctypes.c_long()
    v, i, vref = (np.ascontiguousarray(s[c]) for c in ("vc_v", "il_a", "vref_v"))
    t = lib.lib.time_mpc(
        bd.CLib.ptr(M[0].copy()), float(s["vin_v"][0]), bd.CLib.ptr(v), bd.CLib.ptr(i), bd.CLib.ptr(vref),
        v.size, reps, 1, kw["k"], kw["b"], kw["imax"], ctypes.byref(sink),
    )  # fmt: skip
    return ref.astype(np.int64), hc.astype(np.int64), t * 1e9


def n1_program(s: dict, ctx) -> E.Program:
    from . import bench_decision as bd

    e = s["expert"]
    body = (
        "int mpc_decide(const double *m, double vin, double v, double i, double vref, int N,\n"
        "               double K, double b, double imax);\n"
        "int bn_decide(int k)\n{\n"
        "    return mpc_decide(&BN_M[9 * k], BN_VIN_V[k], BN_VC_V[k], BN_IL_V[k], BN_VREF_V[k], 1, "
        f"{e['k_a_per_v']!r}, {e['i_bias_a']!r}, {e['i_max_a']!r});\n}}\n"
        "void bn_aux(int k, double out[2]) { (void)k; out[0] = 0.0; out[1] = 0.0; }\n"
    ).replace("BN_IL_V", "BN_IL_A")
    states = {
        "m": n1_maps(ctx),
        "vin_v": s["vin_v"],
        "vc_v": s["vc_v"],
        "il_a": s["il_a"],
        "vref_v": s["vref_v"],
    }
    return E.source_program("mpc_n1", bd.C_SOURCE, body, s["vc_v"].size, states, defines=E.NEWLIB_CLOCK)


# ---------------------------------------------------------------------------------------------
# The benchmark
# ---------------------------------------------------------------------------------------------
def flips(target: np.ndarray, host: np.ndarray, margin: np.ndarray, X: np.ndarray | None = None) -> dict:
    """Where the target's decisions differ from the host's, with each state's margin."""
    where = np.flatnonzero(np.asarray(target) != np.asarray(host))
    out = {
        "n": int(where.size),
        "of": int(np.size(host)),
        "states": where.tolist(),
        "margins": [float(margin[k]) for k in where],
        "max_margin": float(np.max(margin[where])) if where.size else None,
        "min_margin_all": float(np.min(margin)) if np.size(margin) else None,
    }
    if X is not None:
        out["state_values"] = [[float(x) for x in X[k]] for k in where]
    return out


def _row(label, counts, size, host_ns, agreement) -> list:
    sm = E.summary(counts)
    linked = size["linked_less_harness"]
    own = size["controller_objects"]
    return [
        label,
        sm["median"],
        sm["worst"],
        sm["us_median_at_clock"],
        sm["us_worst_at_clock"],
        100.0 * sm["period_share_worst"],
        f"{size['elf']['text']}/{size['elf']['data']}/{size['elf']['bss']}",
        f"{linked['text']}/{linked['data']}/{linked['bss']}",
        f"{own['text']}/{own['data']}/{own['bss']}" if own else "-",
        host_ns,
        agreement,
    ]


def run(
    quick: bool = False,
    n_states: int | None = None,
    n_long: int | None = None,
    data_dir: Path | None = None,
    ci: bool = False,
    work: Path | None = None,
) -> dict:
    before = load()
    n_states = n_states or (20 if quick else 100 if ci else 200)
    # --quick (the smoke run of make bench) leaves the long expert to tests/test_embedded.py
    n_long = 0 if ci else (n_long if n_long is not None else (0 if quick else 200))
    cols = [
        "controller",
        "instructions median",
        "instructions worst",
        "us at 168 MHz median",
        "us at 168 MHz worst",
        "% of 50 us, worst",
        "ELF text/data/bss (B)",
        "linked less harness (B)",
        "own objects (B)",
        "host C ns",
        "decisions vs host",
    ]
    tc = E.find_toolchain()
    if tc is None:
        line = E.missing_line()
        return table("embedded", "Decision cost on an emulated Cortex-M4", cols, [], f"not run: {line}",
                     summary={"skipped": line}, load_before=before)  # fmt: skip
    tmp = tempfile.TemporaryDirectory(prefix="bench_embedded_") if work is None else None
    work = Path(work or tmp.name)
    reps = 20 if quick else HOST_REPS
    rows, summ = [], {"clock_hz": E.CLOCK_HZ, "period_us": E.PERIOD_S * 1e6, "toolchain": tc.describe()}
    summ["assumption"] = (
        "one cycle per instruction (QEMU counts executed instructions; it does not model cycles)"
    )
    try:
        s = replay(n_states)
        ctx = context(s)
        k = s["vc_v"].size
        summ["states"] = {"n": k, "source": s["source"]}
        null = E.null_overhead(k, work / "null", tc)
        arrays, features, net_src = network(data_dir)
        from boostnet.network import forward

        X = np.column_stack([s[f] for f in features])
        thr = float(np.asarray(arrays["threshold"]))
        hdec, hscore, hns = host_network(arrays, features, X, float32=False, activation="tansig", reps=reps)
        margin = np.abs(hscore - thr)
        summ["network"] = {
            "source": net_src,
            "hidden": int(np.asarray(arrays["W1"]).shape[0]),
            "threshold": thr,
        }
        nets = {}
        variants = [(False, "tansig"), (True, "tansig")]
        if not ci:
            variants += [(False, "rational"), (True, "rational")]
        for f32, act in variants:
            name = f"ann_{'f32' if f32 else 'f64'}_{act}"
            r = E.run_program(
                E.network_program(arrays, features, {f: s[f] for f in features}, float32=f32, activation=act),
                work / name, tc,
            )  # fmt: skip
            cnt = E.instructions(r, null)
            own_dec, own_score, own_ns = host_network(
                arrays, features, X, float32=f32, activation=act, reps=reps
            )
            fl = flips(r.decisions, hdec, margin, X)
            entry = {
                "instructions": E.summary(cnt),
                "size": r.size,
                "host_c_ns": own_ns,
                "flips_vs_host_f64_tansig": fl,
                "equal_to_host_same_build": bool(np.array_equal(r.decisions, own_dec)),
                "score_max_abs_diff_vs_host_same_build": float(np.max(np.abs(r.aux[:, 0] - own_score))),
                "score_max_abs_diff_vs_numpy": float(np.max(np.abs(r.aux[:, 0] - forward(arrays, X)))),
            }
            nets[name] = entry
            agree = (
                f"equal ({k})"
                if fl["n"] == 0
                else f"{fl['n']} flips of {k} (max margin {fl['max_margin']:.2g})"
            )
            prec = "float32" if f32 else "float64"
            rows.append(
                _row(
                    f"ANN {X.shape[1]}-{summ['network']['hidden']}-1 {prec} {act}", cnt, r.size, own_ns, agree
                )
            )
        summ["networks"] = nets
        # the N = 1 expert
        ref, hc, n1_ns = host_n1(s, ctx, reps)
        r = E.run_program(n1_program(s, ctx), work / "mpc_n1", tc)
        cnt = E.instructions(r, null)
        eq = bool(np.array_equal(r.decisions, ref)) and (hc is None or bool(np.array_equal(r.decisions, hc)))
        summ["expert_n1"] = {
            "instructions": E.summary(cnt),
            "size": r.size,
            "host_c_ns": n1_ns,
            "equal_to_host": eq,
            "flips_vs_numpy": int(np.sum(r.decisions != ref)),
        }
        rows.append(
            _row("MPC N = 1 (current reference), float64", cnt, r.size, n1_ns, "equal" if eq else "DIFFER")
        )
        # the long expert
        if n_long:
            summ["expert_long"] = _long(n_long, work, tc, reps=3 if quick else 20)
            el = summ["expert_long"]
            rows.append(
                _row(el["label"], np.asarray(el["counts"]), el["size"], el["host_c_ns"], el["agreement"])
            )
            e32 = el["float32"]
            rows.append(
                _row(
                    el["label"].replace("float64", "float32"),
                    np.asarray(e32["counts"]),
                    e32["size"],
                    e32["host_c_ns"],
                    e32["agreement"],
                )
            )
    finally:
        if tmp is not None:
            tmp.cleanup()
    summ.update(_verdicts(summ))
    note = (
        f"Instructions executed per decision on QEMU {E.MACHINE} (Cortex-M4, fpv4-sp-d16: float32 in hardware, "
        "float64 in newlib's soft float), -O2; the harness's own cost per decision (a null controller, same "
        "loop) subtracted. Counted from the one-instruction-per-block exec log (exact); the long expert with "
        "-icount shift=0 and SysTick (+-40 instructions). Time and share of the 50 us period at 168 MHz "
        "ASSUMING ONE CYCLE PER INSTRUCTION: real silicon adds flash wait states (5 at 168 MHz on an STM32F4, "
        "partly hidden by its prefetch/ART cache), 14-cycle VDIV/VSQRT, multi-cycle loads and branches. "
        "Sizes: the whole ELF (states linked in), the ELF less start-up and harness (controller + libm and "
        "soft-float helpers; the long expert's tables and the states are in it), the controller's own "
        "objects. Host C ns: the same code compiled here (cc -O2) in this run. Flips: against the host's "
        "float64 tansig decisions, margin = |host score - threshold|; for the long expert's float32 variant, "
        "against the float64 expert's decisions, margin = the relative gap of its two first-move costs."
    )
    return table("embedded", "Decision cost on an emulated Cortex-M4 (instructions per decision)", cols, rows,
                 note, targets={"period_us": E.PERIOD_S * 1e6, "clock_hz": E.CLOCK_HZ}, summary=summ,
                 load_before=before)  # fmt: skip


def _long(n: int, work: Path, tc, reps: int) -> dict:
    from boostnet.controllers import make_expert, mpc_long_c

    s = replay(n, expert="mpc_long")
    ctx = context(s)
    ctrl = make_expert(s["expert"])
    k = s["vc_v"].size
    idx, cost, nodes = mpc_long_c.solve_c(ctrl, s["vc_v"], s["il_a"], s["vref_v"], ctx)
    host_ns = mpc_long_c.time_decisions(ctrl, s["vc_v"], s["il_a"], s["vref_v"], ctx, "bnb", reps)[
        "ns_per_decision"
    ]
    null = E.null_overhead(k, work / "null_long", tc, "systick")
    prog = E.long_expert_program(
        ctrl, s["vc_v"], s["il_a"], s["vref_v"], s["g_s"], s["vin_v"], s["model"], s["t_s"]
    )
    r = E.run_program(prog, work / "mpc_long", tc, "systick", timeout=1800)
    cnt = E.instructions(r, null)
    same = bool(np.array_equal(r.decisions, idx % 2))
    same_cost = bool(np.array_equal(r.aux[:, 0], cost, equal_nan=True))
    same_nodes = bool(np.array_equal(r.aux[:, 1], nodes.astype(np.float64)))
    worst = int(np.argmax(cnt))
    f32 = _long_f32(ctrl, s, ctx, idx % 2, work, tc, reps, null)
    return {
        "label": f"long expert (N = {ctrl.horizon if hasattr(ctrl, 'horizon') else len(ctrl.blocks)}, bnb), float64",
        "states": {"n": k, "source": s["source"]},
        "instructions": E.summary(cnt),
        "counts": cnt.tolist(),
        "nodes": nodes.tolist(),
        "instructions_per_node_median": float(np.median(cnt / np.maximum(nodes, 1))),
        "worst_state": {
            "index": worst,
            "nodes": int(nodes[worst]),
            "vc_v": float(s["vc_v"][worst]),
            "il_a": float(s["il_a"][worst]),
        },  # fmt: skip
        "size": r.size,
        "host_c_ns": host_ns,
        "equal_to_host": same,
        "cost_bit_equal": same_cost,
        "nodes_equal": same_nodes,
        "agreement": "equal (decision, cost, nodes)" if same and same_cost and same_nodes else "DIFFER",
        "counter": f"-icount shift=0, SysTick: {E.TICK_INSTRUCTIONS} instructions per tick",
        "float32": f32,
    }


def _long_f32(ctrl, s: dict, ctx, host_dec: np.ndarray, work: Path, tc, reps: int, null=None) -> dict:
    """mpc_long.c built as its float32 variant (MPC_LONG_FLOAT32: the arithmetic, the tables and
    the states in single precision), on the target and on this host: instructions, size, host ns,
    and its flips against the host's float64 decisions with the margin of each: how far apart the
    expert's two costs (the best sequence starting OFF and the best starting ON) were."""
    k = s["vc_v"].size
    args = (ctrl, s["vc_v"], s["il_a"], s["vref_v"], s["g_s"], s["vin_v"], s["model"], s["t_s"])
    prog = E.long_expert_program(*args, float32=True)
    if null is None:  # the float64 build's, same states and counter, when it ran first
        null = E.null_overhead(k, work / "null_long_f32", tc, "systick")
    r = E.run_program(prog, work / "mpc_long_f32", tc, "systick", timeout=1800)
    cnt = E.instructions(r, null)
    own_dec, own_ns = E.host_run(prog, work / "mpc_long_f32_host", reps=reps)
    costs = ctrl.first_move_costs(s["vc_v"], s["il_a"], s["vref_v"], ctx)
    gap = np.abs(costs[:, 1] - costs[:, 0])
    rel = gap / np.maximum(np.minimum(costs[:, 0], costs[:, 1]), 1e-300)
    fl = flips(r.decisions, host_dec, rel, np.column_stack([s["vc_v"], s["il_a"], s["vref_v"]]))
    fl["absolute_cost_gaps"] = [float(gap[j]) for j in fl["states"]]
    return {
        "instructions": E.summary(cnt),
        "counts": cnt.tolist(),
        "size": r.size,
        "host_c_ns": own_ns,
        "equal_to_host_same_build": bool(np.array_equal(r.decisions, own_dec)),
        "flips_vs_host_f64": fl,
        "margin": "relative gap of the expert's two first-move costs, |c_on - c_off| / min(c_off, c_on)",
        "agreement": (
            f"equal ({k})"
            if fl["n"] == 0
            else f"{fl['n']} flips of {k} (max relative cost gap {fl['max_margin']:.2g})"
        ),
    }


def _verdicts(summ: dict) -> dict:
    """The ANN against each expert on the target (instructions, median and worst) and on the host."""
    ann = (summ.get("networks") or {}).get("ann_f32_tansig")
    ann64 = (summ.get("networks") or {}).get("ann_f64_tansig")
    out = {}
    for key in ("expert_n1", "expert_long"):
        ex = summ.get(key)
        if not ex or not ann:
            continue
        out[f"ann_f32_cheaper_than_{key}_target"] = bool(
            ann["instructions"]["worst"] < ex["instructions"]["worst"]
        )
        out[f"ann_f64_cheaper_than_{key}_target"] = bool(
            ann64["instructions"]["worst"] < ex["instructions"]["worst"]
        )
        out[f"{key}_over_ann_f32_instructions_median"] = (
            ex["instructions"]["median"] / ann["instructions"]["median"]
        )
        if ex.get("host_c_ns") and ann64.get("host_c_ns"):
            out[f"ann_f64_cheaper_than_{key}_host"] = bool(ann64["host_c_ns"] < ex["host_c_ns"])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_embedded", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--states", type=int, default=None, help="replayed states (default 200; --ci 100)")
    ap.add_argument("--long-states", type=int, default=None, help="states for the long expert (default 200)")
    ap.add_argument(
        "--ci", action="store_true", help="the small case: float64/float32 network and N = 1, 100 states"
    )
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--data-dir", default=None, help="a data folder with train/br (default: the hand-built network)"
    )
    ap.add_argument("--out", default=None, help="write the section as JSON here")
    a = ap.parse_args(argv)
    for key, v in (("--states", a.states), ("--long-states", a.long_states)):
        if v is not None and (v < 1 or v > 5000) and not (key == "--long-states" and v == 0):
            print(f"error: {key}={v} is not allowed: expected an integer in 1..5000", file=sys.stderr)
            return 2
    if a.data_dir is not None and not Path(a.data_dir).is_dir():
        print(f"error: --data-dir={a.data_dir} is not allowed: expected an existing folder", file=sys.stderr)
        return 2
    t = run(a.quick, a.states, a.long_states, a.data_dir, a.ci)
    if "skipped" in t["summary"]:
        print(f"error: {t['summary']['skipped']}", file=sys.stderr)
        return 2
    text = json.dumps(t, indent=1, sort_keys=True, default=str)
    if a.out:
        from boostnet import artifact_io

        artifact_io.write_text(text + "\n", Path(a.out))
    for r in t["rows"]:
        print(" | ".join(str(x) if not isinstance(x, float) else f"{x:.4g}" for x in r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
