"""cost: what one control decision costs, the expert MPC against the trained networks.

Reads ``train/<model>/`` (the networks of ``train.models``) and ``split/test.parquet`` (the states
the decisions are made at: at most :data:`MAX_STATES`, evenly spaced). Writes
``cost/decision_cost.json`` (``boostnet.decision_cost.measure``): analytic operations per
decision and how often the C implementations decide as the project's controllers (deterministic),
and under ``decision_time`` the C -O2 times per decision of this machine with their spread and the
machine named (measured, so they differ by run: lineage hashes the file without that key, so
``meta.json`` stays byte-identical). A few seconds at any scale. The report's computation claim
reads it.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

import boostnet
from boostnet import artifact_io, decision_cost

from . import settings
from .lineage import StageRun

MAX_STATES = 2000


def run(cfg) -> dict:
    st = settings.load(cfg)
    stage = StageRun(cfg, "cost")
    test = stage.parquet("split/test.parquet", "split", artifact_io.SAMPLE_COLUMNS)
    idx = np.unique(np.linspace(0, len(test) - 1, min(len(test), MAX_STATES)).round().astype(int))
    states = test.iloc[idx].reset_index(drop=True) if len(test) else test
    nets = {}
    for m in st.train.models:
        arrays, meta = stage.network(f"train/{m}", "train")
        nets[m] = (arrays, meta, stage.read_hashes[f"train/{m}/weights.npz"])
    res = decision_cost.measure(asdict(st.expert), asdict(st.plant), states, nets)
    res["states"]["rows_of_split"] = len(test)
    meta = {"stage": "cost", "boostnet_version": boostnet.__version__}
    with stage:
        artifact_io.write_json(res, stage.out() / "decision_cost.json")
        stage.commit(meta)
    ns = res["decision_time"]["ns_per_decision"]
    parts = [f"{k} {v['median']:.1f} ns" for k, v in ns.items()] or [res["decision_time"].get("error", "")]
    ops = [f"mpc {res['expert']['ops']}" if res["expert"].get("measured") else "mpc -"]
    ops += [f"{k} {v['ops']:.0f}" for k, v in res["networks"].items()]
    print(
        f"cost: ops per decision {', '.join(ops)}; C {', '.join(parts)} ({len(states)} states) -> "
        f"{stage.root / 'cost'}"
    )
    return res
