"""Decision cost of the imitating network against both experts, in C compiled here (``make long``).

    python -m bench.expert_cost --data-dir data/long --out reports/long/decision_cost.json

Measured side by side in one process, on the states the long-horizon expert visited in closed loop
(``evaluate/traces.parquet``: controller ``mpc`` on ``paper_normal``):

* the long-horizon expert of this data folder (``simulate/meta.json``'s expert config): C branch
  and bound and C full enumeration (``boostnet.controllers.mpc_long_c``, timed inside C), nodes per
  decision, and numpy batched enumeration over all states at once;
* the default N = 1 current-reference expert (conf/expert/mpc.yaml's law, hand-written C of
  ``bench.bench_decision``);
* the trained networks ``train/br`` and ``train/mlp`` of this folder, as ``bench.bench_decision``'s
  C network (scaling, affine, tanh, threshold).

Operations: the network's analytic count (``bench_decision.ann_ops``); the long expert's estimate
is nodes x the study's operations per node for it (``bench.expert_study.ops_per_node``,
read off mpc_long.c).
Each time is the median of ``--repeats`` interleaved runs; the machine's load average is recorded.
The networks' weights are identified by their sha256, so a report can tell a stale measurement.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from boostnet import artifact_io
from boostnet.controllers import make_expert
from boostnet.controllers.base import ControlContext
from boostnet.network import load_network
from boostnet.plant import PlantParams

from . import bench_decision as bd
from . import expert_study as study
from . import load


def _states(data: Path):
    tr = pd.read_parquet(data / "evaluate" / "traces.parquet")
    tr = tr[(tr["controller"] == "mpc") & (tr["scenario"] == "paper_normal")].dropna(subset=["vc_v", "il_a"])
    if tr.empty:
        raise SystemExit(
            f"error: {data}/evaluate/traces.parquet has no mpc run on paper_normal (run evaluate)"
        )
    return (tr[c].to_numpy(np.float64) for c in ("vc_v", "il_a", "vref_v", "load_ohm"))


def _context(meta: dict, load_ohm: np.ndarray) -> ControlContext:
    pl = meta["config"]["plant"]
    b = load_ohm.size
    p = PlantParams.broadcast(b, pl["l_h"], pl["c_f"], pl["rl_ohm"])
    g = np.where(np.isfinite(load_ohm), 1.0 / load_ohm, 0.0)
    t_s = 1.0 / float(pl["fs_hz"])
    return ControlContext.at(p, g, np.full(b, pl["vin_v"]), t_s)


def run(data: Path, repeats: int = 5) -> dict:
    from boostnet.controllers import mpc_long_c

    meta = json.loads((data / "simulate" / "meta.json").read_text())
    expert_cfg = meta["config"]["expert"]
    if expert_cfg.get("cost") != "voltage":
        raise SystemExit(
            f"error: {data} was not made with the long-horizon expert (expert.cost={expert_cfg.get('cost')!r})"
        )
    vc, il, vref, load_ohm = _states(data)
    ctx = _context(meta, load_ohm)
    expert = make_expert(expert_cfg)
    ops_per_node = study.ops_per_node(expert, ctx)
    lib, compiler = bd.build_c()
    if lib is None:
        raise SystemExit(f"error: {compiler}")
    nets = {}
    for model in ("br", "mlp"):
        folder = data / "train" / model
        if (folder / "weights.npz").is_file():
            arrays, nmeta = load_network(folder)
            nets[model] = {
                "arrays": arrays,
                "hidden": int(arrays["W1"].shape[0]),
                "sha256": artifact_io.file_sha256(folder / "weights.npz"),
                "features": nmeta.get("features"),
            }
    # The N = 1 expert's one-period maps at the states' load (paper_normal: one load).
    m1 = bd.maps_tuple(ctx)
    m1_arr = np.array(m1)
    n = vc.size
    samples = {"bnb": [], "enumerate": [], "numpy": [], "n1": [], **{k: [] for k in nets}}
    nodes = {}
    load_before = load()
    for _ in range(repeats):
        for search in ("bnb", "enumerate"):
            t = mpc_long_c.time_decisions(expert, vc, il, vref, ctx, search, repeat=3)
            samples[search].append(t["ns_per_decision"])
            nodes[search] = t["nodes_per_decision"]
        t0 = time.perf_counter()
        expert.enumerate(vc[:2000], il[:2000], vref[:2000], _context(meta, load_ohm[:2000]))
        samples["numpy"].append((time.perf_counter() - t0) / 2000 * 1e9)
        sink = ctypes.c_long(0)
        k, b, imax = 10.0, 6.5, 40.0
        samples["n1"].append(
            1e9
            * lib.lib.time_mpc(
                lib.ptr(m1_arr),
                float(ctx.vin_v[0]),
                lib.ptr(vc),
                lib.ptr(il),
                lib.ptr(vref),
                n,
                20,
                1,
                k,
                b,
                imax,
                ctypes.byref(sink),
            )
        )
        for model, net in nets.items():
            args, keep = bd._c_ann_args(net["arrays"])
            samples[model].append(
                1e9
                * lib.lib.time_ann(*args, lib.ptr(vc), lib.ptr(il), lib.ptr(vref), n, 20, ctypes.byref(sink))
            )
    med = {k: float(np.median(v)) for k, v in samples.items() if v}
    spread = {k: [float(np.min(v)), float(np.max(v))] for k, v in samples.items() if v}
    out = {
        "about": "ns per decision in C -O2 (median of repeats, min-max beside); ops: analytic counts",
        "compiler": compiler,
        "machine": {"cpus": os.cpu_count(), "load_before": load_before, "load_after": load()},
        "states": {"source": "evaluate/traces.parquet: mpc on paper_normal", "n": int(n)},
        "expert_long": {
            "config": expert_cfg,
            "span_ms": 1e3 * expert.span_s(ctx.t_s),
            "sequences": 2**expert.horizon,
            "c_bnb_ns": med["bnb"],
            "c_bnb_ns_range": spread["bnb"],
            "c_enumerate_ns": med["enumerate"],
            "c_enumerate_ns_range": spread["enumerate"],
            "numpy_batched_ns": med["numpy"],
            "nodes_bnb": nodes["bnb"],
            "nodes_enumerate": nodes["enumerate"],
            "ops_bnb": nodes["bnb"] * ops_per_node,
            "ops_enumerate": nodes["enumerate"] * ops_per_node,
            "ops_per_node": ops_per_node,
        },
        "expert_n1": {
            "law": "N = 1 current-reference MPC (K 10 A/V, b 6.5 A, 40 A), hand-written C",
            "c_ns": med["n1"],
            "c_ns_range": spread["n1"],
            "ops": bd.mpc_ops(1),
        },
        "networks": {
            model: {
                "hidden": net["hidden"],
                "weights_sha256": net["sha256"],
                "c_ns": med[model],
                "c_ns_range": spread[model],
                "ops": bd.ann_ops(net["hidden"]),
                "w_tanh": bd.W_TANH,
            }
            for model, net in nets.items()
        },
    }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data-dir", type=Path, default=Path("data/long"))
    ap.add_argument("--out", type=Path, default=Path("reports/long/decision_cost.json"))
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    res = run(a.data_dir, a.repeats)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    from boostnet.report.provenance import write_vouched_json

    write_vouched_json(res, a.out)  # with decision_cost.meta.json: the report reads it only so
    e, n1 = res["expert_long"], res["expert_n1"]
    nets = ", ".join(f"{k} ({v['hidden']} neurons) {v['c_ns']:.0f} ns" for k, v in res["networks"].items())
    print(
        f"decision cost (C): long expert bnb {e['c_bnb_ns']:.0f} ns ({e['nodes_bnb']:.0f} nodes), enumerate "
        f"{e['c_enumerate_ns']:.0f} ns; N = 1 expert {n1['c_ns']:.1f} ns; {nets} -> {a.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
