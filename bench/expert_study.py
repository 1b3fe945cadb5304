"""The study of the long-horizon expert itself: prediction span x blocking x cost weights.

    python -m bench.expert_study --out DIR            # full grid, both plants (~10 min on 2 cores)
    python -m bench.expert_study --out DIR --quick    # 3 configs, 100 mF, 0.15 s scenarios (test)

Every configuration of :class:`~boostnet.controllers.mpc_long.LongHorizonMPC` in the grid (and the
N = 1 current-reference expert, :class:`~boostnet.controllers.mpc.MPC`'s default, as a reference
point) runs in closed loop (``search: bnb``, ``i_limit_a: 40``) on the three paper scenarios, on
both plants (``paper``: C = 100 mF, ``paper_100uF``: C = 100 uF). Written into DIR:

* ``expert_study.parquet``: long form, one row per plant x config x scenario x segment x metric
  (every metric of :mod:`boostnet.metrics`), with the configuration's parameters as columns;
* ``expert_study.json``: per plant x config the worst case over all segments of the three
  scenarios, the decision cost (nodes, C and numpy ns per decision, operations per decision), the
  verdict ``regulates`` (:data:`RULE`), and per plant the cheapest config that regulates;
* ``expert_study.md``: the same as tables, with the rule, the operation count and what the data
  shows per plant (sentences built from the numbers);
* ``figures/expert_pareto.png``: C bnb ns per decision vs worst-case settling time.

Decision cost is measured on the config's own closed-loop states of ``paper_normal`` (2000 of its
16 001 samples, evenly spaced): C time clocked inside C (:func:`time_decisions`), median of
:data:`C_REPEATS` repeats; numpy: one batched :meth:`LongHorizonMPC.enumerate` over the 2000 states,
median of :data:`NUMPY_REPEATS`. Timings on shared cores are noisy: the load average is recorded.

Operations per decision (the arithmetic of ``mpc_long.c``, conducting path): see
:func:`ops_per_pair`; a node is one successor state (the C ``nodes`` counter), so
ops per decision = nodes x ops per pair / 2.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from boostnet.controllers.base import ControlContext
from boostnet.controllers.mpc_long import LongHorizonMPC
from boostnet.controllers.mpc_long_c import time_decisions
from boostnet.pipeline.paths import ROOT, SCENARIO_DIR
from boostnet.plant import PlantParams
from boostnet.scenario import PAPER_SCENARIOS, load_scenario, parse_scenario
from boostnet.simulation import simulate
from boostnet.text import plural

from . import load

PLANTS = {
    "paper": dict(vin_v=70.0, l_h=0.01, rl_ohm=0.08, c_f=0.1, fs_hz=20000.0),
    "paper_100uF": dict(vin_v=70.0, l_h=0.01, rl_ohm=0.08, c_f=1e-4, fs_hz=20000.0),
}
PLANT_LABEL = {"paper": "C = 100 mF", "paper_100uF": "C = 100 uF"}
METRIC_OPTIONS = dict(pwm=False, band=0.02, steady_window_s=0.01, diverge_v=1000.0)
#: The verdict: on every segment of all three scenarios.
RULE = {"abs_sse_max_v": 0.1, "settling_max_s": 0.1, "peak_il_max_a": 40.0}
RULE_TEXT = (
    "regulates = on every segment of every scenario (the three paper scenarios; --quick: its two), "
    "|steady_state_error_v| <= 0.1 V "
    "and settling_time_s <= 0.1 s (never settling fails) and peak_il_a <= 40 A "
    "(a NaN, i.e. a diverged run, fails)"
)
I_LIMIT_A = 40.0
REF_ID = "N1_current_ref"
N_STATES = 2000  # closed-loop states of paper_normal for the decision-cost measurements
C_REPEATS = 5
NUMPY_REPEATS = 3  # 2 only where one call takes over NUMPY_SLOW_S (N = 12 with split blocks)
NUMPY_SLOW_S = 2.0
C_TARGET_S = 0.03  # one C measurement lasts at least about this long (inner repeats) ...
C_MAX_S = 0.2  # ... and at most about this (fewer states for the slow full enumeration)
GOAL_SETTLING_S = 0.1


# ---------------------------------------------------------------------------------------------
# Configurations
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Config:
    horizon: int
    blocking: tuple
    weight_by_length: bool = False
    w_v: float = 1.0
    w_i: float = 0.0
    load_feedforward: bool = False
    i_limit_a: float | None = I_LIMIT_A
    reference: bool = False
    w_sw: float = 0.0  # the N = 1 current-reference expert (MPC's default)
    k_a_per_v: float = 10.0  # K of the current-reference term (expert=mpc_100uF: 0.1 A/V)

    @property
    def id(self) -> str:
        if self.reference:
            return REF_ID
        s = f"N{self.horizon}_b{'-'.join(map(str, self.blocking))}_{'len' if self.weight_by_length else 'end'}"
        if self.w_v != 1.0:
            s += f"_wv{self.w_v:g}"
        if self.w_i:
            s += f"_wi{self.w_i:g}" + ("ff" if self.load_feedforward else "")
        if self.w_sw:
            s += f"_sw{self.w_sw:g}"
        if self.k_a_per_v != 10.0:
            s += f"_K{self.k_a_per_v:g}"
        return s

    def controller(self, search: str = "bnb") -> LongHorizonMPC:
        return LongHorizonMPC(
            horizon=self.horizon,
            blocking=list(self.blocking),
            w_v=self.w_v,
            w_i=self.w_i,
            w_sw=self.w_sw,
            k_a_per_v=self.k_a_per_v,
            load_feedforward=self.load_feedforward,
            i_limit_a=self.i_limit_a,
            weight_by_length=self.weight_by_length,
            search=search,
        )

    def blocks(self) -> list[int]:
        return self.controller().blocks

    def columns(self, t_s: float) -> dict:
        """The parameters as table columns (parquet and JSON)."""
        blocks = self.blocks()
        return {
            "config": self.id,
            "expert": "mpc_n1_current_reference" if self.reference else "mpc_long",
            "horizon": self.horizon,
            "blocking": "-".join(map(str, self.blocking)),
            "blocks": "-".join(map(str, blocks)),
            "span_ms": sum(blocks) * t_s * 1e3,
            "n_sequences": 2**self.horizon,
            "weight_by_length": self.weight_by_length,
            "w_v": self.w_v,
            "w_i": self.w_i,
            "w_sw": self.w_sw,
            "k_a_per_v": self.k_a_per_v,
            "load_feedforward": self.load_feedforward,
            "i_limit_a": float("nan") if self.i_limit_a is None else self.i_limit_a,
            "search": "bnb",
        }


REFERENCE = Config(horizon=1, blocking=(1,), w_v=0.0, w_i=1.0, i_limit_a=None, reference=True)
HORIZONS = (6, 8, 10, 12)
PATTERNS = ((1, 5), (1, 10), (1, 20), (1, 40), (1, 2, 4, 8, 16, 32))
FINE_PATTERNS = ((1, 2), (1, 3), (1, 1, 2, 4, 8))  # 100 uF only


K_100UF = (0.05, 0.1, 0.2, 0.5)


def grid(plant: str, quick: bool = False) -> list[Config]:  # noqa: C901 (tools/complexity.txt)
    """The configurations studied on ``plant``, the N = 1 reference first.

    Both plants: N x pattern x {block ends, weighted by length} with the voltage cost, and the
    current-reference term (w_i = 0.02, load feedforward) with weighting (its unweighted twin is
    left out: the unweighted voltage cost already shows what dropping the weighting does).
    Both plants, the switching term (changes inside the sequence, w_sw in {0.3, 0.5, 1}) on
    length-weighted [1, m] patterns, m in {20, 25, 30}, N in {6, 8, 10} (100 uF: N = 8), with the
    m = 25 and 30 patterns also without it.
    100 uF (the hard plant) also: the finer patterns at N in {8, 12} with w_i in {0, 0.02, 0.2, 1}
    (unweighted as well for w_i = 0), heavier current terms on coarse blocks, and the current
    reference alone (w_v = 0) at longer horizons."""
    if quick:
        return [
            REFERENCE,
            Config(6, (1, 5), weight_by_length=True),
            Config(10, (1, 20), weight_by_length=True),
        ]
    out = [REFERENCE]
    for n in HORIZONS:
        for pat in PATTERNS:
            out.append(Config(n, pat, weight_by_length=False))
            out.append(Config(n, pat, weight_by_length=True))
            out.append(Config(n, pat, weight_by_length=True, w_i=0.02, load_feedforward=True))
    for n in (6, 8, 10) if plant == "paper" else (8,):  # 100 uF: one N (nothing there regulates)
        for m in (20, 25, 30):
            if m != 20:
                out.append(Config(n, (1, m), weight_by_length=True))
            for w_sw in (0.3, 0.5, 1.0):
                out.append(Config(n, (1, m), weight_by_length=True, w_sw=w_sw))
    if plant == "paper_100uF":
        for n in (8, 12):
            for pat in FINE_PATTERNS:
                out.append(Config(n, pat, weight_by_length=False))
                out.append(Config(n, pat, weight_by_length=True))
                for w_i in (0.02, 0.2, 1.0):
                    out.append(Config(n, pat, weight_by_length=True, w_i=w_i, load_feedforward=True))
        for pat in ((1, 5), (1, 20)):
            for w_i in (0.2, 1.0):
                out.append(Config(10, pat, weight_by_length=True, w_i=w_i, load_feedforward=True))
        out.append(Config(6, (1,), w_v=0.0, w_i=1.0))  # MPC's current reference at N = 6, limited
        out.append(Config(6, (1,), w_v=0.0, w_i=1.0, load_feedforward=True))
        for pat in ((1, 2), (1, 5)):
            out.append(Config(8, pat, weight_by_length=True, w_v=0.0, w_i=1.0, load_feedforward=True))
        # The current-reference gain range that regulates 100 uF at N = 1 (expert=mpc_100uF's K scan:
        # 0.05-0.5 A/V), at N = 6 without blocking and at N = 8 over [1, 2]
        for k in K_100UF:
            out.append(Config(6, (1,), w_v=0.0, w_i=1.0, load_feedforward=True, k_a_per_v=k))
            out.append(
                Config(8, (1, 2), weight_by_length=True, w_v=0.0, w_i=1.0, load_feedforward=True, k_a_per_v=k)
            )
    ids = [c.id for c in out]
    assert len(ids) == len(set(ids)), "duplicate config ids"
    return out


def scenarios(quick: bool) -> list:
    if not quick:
        return [load_scenario(n, SCENARIO_DIR, ROOT, default_vin_v=70.0) for n in PAPER_SCENARIOS]
    # paper_normal's first 0.15 s, and the same start-up with a load step (20 -> 15 ohm) at 0.13 s
    base = dict(vref_v=[[0.0, 95.0]], initial={"vc_v": 70.0, "il_a": 0.0})
    return [
        parse_scenario(dict(base, name="paper_normal", duration_s=0.15, load_ohm=[[0.0, 20.0]])),
        parse_scenario(
            dict(base, name="quick_load_step", duration_s=0.3, load_ohm=[[0.0, 20.0], [0.13, 15.0]])
        ),
    ]


# ---------------------------------------------------------------------------------------------
# Operation count of one search node (mpc_long.c, visit() and off_piece(), conducting path)
# ---------------------------------------------------------------------------------------------
#: Per OFF piece: two affine maps (2 x (3 mul + 2 add) = 10), the DCM screen (blocked: 2 compares;
#: the slope vin - rl i - v at both ends: 2 x (1 mul + 2 sub + 1 compare) = 8; i_new < 0: 1).
OPS_OFF_PIECE = 10 + 2 + 8 + 1
OPS_ON = 4  # i = a_i i + vin b_i (2 mul + 1 add), v = a_v v (1 mul)
OPS_SEARCH = 5  # per pair: order the children (1 compare), per child feasibility + bound (2 x 2)
OPS_DOC = (
    "ops per successor pair (one visit() in mpc_long.c, which adds 2 nodes) = "
    f"{OPS_OFF_PIECE} per OFF piece (two affine maps 10, DCM screen 11) + {OPS_ON} ON + "
    "2 x [4 voltage term (sub, square, weight, add) + 4 current term if w_i > 0 + 1 length weight "
    "if weighted + 3 switching term if w_sw > 0 + 1 accumulate + 2 current limit (sub, max)] + i_ref once if w_i > 0 "
    "(5, or 8 with load feedforward) + "
    f"{OPS_SEARCH} search control (child order, feasibility and bound compares); averaged over the "
    "moves with weight 2^j (the nodes at depth j of the full tree); ops per node = that / 2. "
    "Arithmetic and compares count 1 each; the rare DCM path (zero search with exp/cosh, "
    "tens of calls) and memory traffic are not counted"
)


def ops_per_pair(ctrl: LongHorizonMPC, pieces: int) -> float:
    """Operations of one visit() (both children) at a move whose OFF block has ``pieces`` pieces."""
    stage = 0
    if ctrl.w_v:
        stage += 4
    if ctrl.w_i:
        stage += 4
    if ctrl.weight_by_length:
        stage += 1
    if ctrl.w_sw:
        stage += 3  # compare with the parent's move, multiply, add
    stage += 1
    if ctrl.i_limit_a is not None:
        stage += 2
    i_ref = (8 if ctrl.load_feedforward else 5) if ctrl.w_i else 0
    return OPS_OFF_PIECE * pieces + OPS_ON + 2 * stage + i_ref + OPS_SEARCH


def ops_per_node(ctrl: LongHorizonMPC, ctx: ControlContext) -> float:
    """Operations per node of ``ctrl``'s search (its block pieces at the load of ``ctx``)."""
    pieces = ctrl.block_maps(ctx)["pieces"]
    per = np.array([ops_per_pair(ctrl, len(pieces[m])) for m in ctrl.blocks])
    w = 2.0 ** np.arange(len(ctrl.blocks))
    return float(np.sum(per * w) / np.sum(w) / 2.0)


# ---------------------------------------------------------------------------------------------
# Closed loop and decision cost
# ---------------------------------------------------------------------------------------------
def closed_loop(cfg: Config, plant: dict, scs: list):
    """(long-form metrics, paper_normal's measured (vc, il) samples, wall seconds)."""
    t0 = time.perf_counter()
    res = simulate(scs, cfg.controller("bnb"), plant, on_diverge="record")
    m = res.metrics(**METRIC_OPTIONS).drop(columns="controller")
    b = [s.name for s in scs].index("paper_normal")
    states = (res.vc_meas_v[:, b].copy(), res.il_meas_a[:, b].copy())
    return m, states, time.perf_counter() - t0


def state_context(plant: dict, vc, il):
    """The states as a batch of paper_normal columns: 20 ohm, 70 V in, 95 V reference."""
    n = vc.size
    p = PlantParams.broadcast(n, plant["l_h"], plant["c_f"], plant["rl_ohm"])
    g = np.full(n, 1.0 / 20.0)
    t_s = 1.0 / plant["fs_hz"]
    ctx = ControlContext.at(p, g, np.full(n, 70.0), t_s)
    return ctx, np.full(n, 95.0)


def pick_states(states, n: int):
    vc, il = states
    ok = np.isfinite(vc) & np.isfinite(il)
    vc, il = vc[ok], il[ok]
    idx = np.round(np.linspace(0, vc.size - 1, n)).astype(int)  # repeats if fewer than n survive
    return np.ascontiguousarray(vc[idx]), np.ascontiguousarray(il[idx])


def c_timing(cfg: Config, plant: dict, vc, il, search: str, repeats: int) -> dict:
    """C ns per decision: median of ``repeats``; the number of states and inner repeats chosen so
    that one measurement takes about C_TARGET_S..C_MAX_S."""
    k = min(100, vc.size)
    ctx, vref = state_context(plant, vc[:k], il[:k])
    est = time_decisions(cfg.controller(), vc[:k], il[:k], vref, ctx, search, repeat=1)["ns_per_decision"]
    n = vc.size if est * vc.size <= C_MAX_S * 1e9 else max(k, int(C_MAX_S * 1e9 / max(est, 1.0)))
    inner = int(min(200, max(1, math.ceil(C_TARGET_S * 1e9 / max(est * n, 1.0)))))
    ctx, vref = state_context(plant, vc[:n], il[:n])
    ctrl = cfg.controller()
    time_decisions(ctrl, vc[:n], il[:n], vref, ctx, search, repeat=1)  # warm: maps, caches
    runs = [time_decisions(ctrl, vc[:n], il[:n], vref, ctx, search, repeat=inner) for _ in range(repeats)]
    ns = [r["ns_per_decision"] for r in runs]
    return {
        "ns": float(np.median(ns)),
        "ns_samples": ns,
        "nodes": runs[0]["nodes_per_decision"],
        "states": n,
        "inner_repeat": inner,
    }


def numpy_timing(cfg: Config, plant: dict, vc, il, repeats: int) -> dict:
    ctx, vref = state_context(plant, vc, il)
    ctrl = cfg.controller("enumerate")
    ctrl.block_maps(ctx)  # warm: the block maps are built once per load
    ts = []
    for k in range(repeats):
        if k == 2 and min(ts) > NUMPY_SLOW_S:
            break  # two calls of several seconds each: their median is the mean
        gc.collect()
        t0 = time.perf_counter()
        ctrl.enumerate(vc, il, vref, ctx)
        ts.append(time.perf_counter() - t0)
    ns = [t / vc.size * 1e9 for t in ts]
    return {"ns": float(np.median(ns)), "ns_samples": ns, "states": int(vc.size)}


def decision_cost(cfg: Config, plant: dict, states, quick: bool) -> dict:
    n = 300 if quick else N_STATES
    vc, il = pick_states(states, n)
    bnb = c_timing(cfg, plant, vc, il, "bnb", 3 if quick else C_REPEATS)
    enum = c_timing(cfg, plant, vc, il, "enumerate", 3 if quick else C_REPEATS)
    npy = numpy_timing(cfg, plant, vc, il, 2 if quick else NUMPY_REPEATS)
    ctx, _ = state_context(plant, vc[:10], il[:10])
    opn = ops_per_node(cfg.controller(), ctx)
    return {
        "nodes_bnb": bnb["nodes"],
        "nodes_enumerate": enum["nodes"],
        "c_bnb_ns": bnb["ns"],
        "c_enumerate_ns": enum["ns"],
        "numpy_ns": npy["ns"],
        "ops_per_node": opn,
        "ops_bnb": bnb["nodes"] * opn,
        "ops_enumerate": enum["nodes"] * opn,
        "timing": {"c_bnb": bnb, "c_enumerate": enum, "numpy": npy},
    }


# ---------------------------------------------------------------------------------------------
# Verdicts
# ---------------------------------------------------------------------------------------------
def _max_or_nan(x: pd.Series) -> float:
    """The maximum, NaN when any value is NaN (a segment that never settles / diverged)."""
    return float("nan") if x.isna().any() else float(x.max())


def segment_checks(m: pd.DataFrame) -> pd.DataFrame:
    """Per (scenario, segment): the three quantities of the rule and whether each passes."""
    w = m.pivot(index=["scenario", "segment"], columns="metric", values="value")
    out = pd.DataFrame(index=w.index)
    out["abs_sse_v"] = w["steady_state_error_v"].abs()
    out["settling_s"] = w["settling_time_s"]
    out["peak_il_a"] = w["peak_il_a"]
    out["ripple_pp_v"] = w["ripple_pp_v"]
    out["diverged"] = w["diverged"] > 0
    out["sse_ok"] = out["abs_sse_v"] <= RULE["abs_sse_max_v"]  # NaN compares False: fails
    out["settling_ok"] = out["settling_s"] <= RULE["settling_max_s"]
    out["peak_ok"] = out["peak_il_a"] <= RULE["peak_il_max_a"]
    out["ok"] = out["sse_ok"] & out["settling_ok"] & out["peak_ok"]
    return out


def worst_case(m: pd.DataFrame) -> dict:
    w = m.pivot(index=["scenario", "segment"], columns="metric", values="value")
    chk = segment_checks(m)
    failing = chk.index[~chk["ok"]]
    return {
        "worst_abs_sse_v": _max_or_nan(w["steady_state_error_v"].abs()),
        "worst_settling_s": _max_or_nan(w["settling_time_s"]),
        "worst_overshoot_pct": float(w["overshoot_pct"].max()),
        "worst_ripple_pp_v": _max_or_nan(w["ripple_pp_v"]),
        "mean_switching_freq_hz": float(w["switching_freq_hz"].mean()),
        "worst_peak_il_a": float(w["peak_il_a"].max()),
        "diverged": bool((w["diverged"] > 0).any()),
        "regulates": bool(chk["ok"].all()),
        "fails_sse": int((~chk["sse_ok"]).sum()),
        "fails_settling": int((~chk["settling_ok"]).sum()),
        "fails_peak": int((~chk["peak_ok"]).sum()),
        "failing_segments": [f"{s}/{g}" for s, g in failing],
        "segments": int(len(chk)),
        "failed_criteria": [
            k
            for k, col in (("sse", "sse_ok"), ("settling", "settling_ok"), ("peak", "peak_ok"))
            if not chk[col].all()
        ],
    }


def segment_summary(checks: dict, plant: str, configs: list[str]) -> list[dict]:
    """Per (scenario, segment) over the long-horizon configs: how many pass it, how many diverge
    there, and the best |sse| and settling time reached (with the config)."""
    frames = {c: checks[(plant, c)] for c in configs}
    if not frames:
        return []
    out = []
    for key in next(iter(frames.values())).index:
        col = {c: f.loc[key] for c, f in frames.items()}
        sse = {c: v["abs_sse_v"] for c, v in col.items() if np.isfinite(v["abs_sse_v"])}
        st = {c: v["settling_s"] for c, v in col.items() if np.isfinite(v["settling_s"])}
        b_sse = min(sse, key=sse.get) if sse else None
        b_st = min(st, key=st.get) if st else None
        out.append(
            {
                "segment": f"{key[0]}/{key[1]}",
                "n_pass": int(sum(bool(v["ok"]) for v in col.values())),
                "n_pass_sse": int(sum(bool(v["sse_ok"]) for v in col.values())),
                "n_pass_settling": int(sum(bool(v["settling_ok"]) for v in col.values())),
                "n_settle": len(st),
                "n_diverged": int(sum(bool(v["diverged"]) for v in col.values())),
                "n_configs": len(col),
                "best_abs_sse_v": None if b_sse is None else float(sse[b_sse]),
                "best_abs_sse_config": b_sse,
                "best_settling_s": None if b_st is None else float(st[b_st]),
                "best_settling_config": b_st,
            }
        )
    return out


# ---------------------------------------------------------------------------------------------
# Study
# ---------------------------------------------------------------------------------------------
def run_study(out: Path, quick: bool = False, plants=None, log=print, match: str | None = None) -> dict:
    t_start = time.perf_counter()
    load_before = load()
    scs = scenarios(quick)
    plants = list(plants or (["paper"] if quick else list(PLANTS)))
    frames, rows, checks = [], [], {}
    for plant_name in plants:
        plant = PLANTS[plant_name]
        t_s = 1.0 / plant["fs_hz"]
        configs = [c for c in grid(plant_name, quick) if match is None or match in c.id]
        log(f"{plant_name}: {len(configs)} configs")
        for j, cfg in enumerate(configs):
            m, states, sim_s = closed_loop(cfg, plant, scs)
            cols = cfg.columns(t_s)
            frames.append(m.assign(plant=plant_name, **cols))
            checks[(plant_name, cfg.id)] = segment_checks(m)
            t1 = time.perf_counter()
            cost = decision_cost(cfg, plant, states, quick)
            wc = worst_case(m)
            rows.append(
                {
                    "plant": plant_name,
                    **cols,
                    **wc,
                    **cost,
                    "sim_s": sim_s,
                    "cost_s": time.perf_counter() - t1,
                }
            )
            log(
                f"  [{j + 1}/{len(configs)}] {cfg.id}: settle {_fmt_ms(wc['worst_settling_s'])} ms, "
                f"|sse| {wc['worst_abs_sse_v']:.3g} V, peak {wc['worst_peak_il_a']:.4g} A, "
                f"{'REGULATES' if wc['regulates'] else 'fails'}; bnb {cost['c_bnb_ns']:.0f} ns "
                f"({cost['nodes_bnb']:.0f} nodes), enum {cost['c_enumerate_ns']:.0f} ns, "
                f"numpy {cost['numpy_ns']:.0f} ns; sim {sim_s:.1f} s + cost {rows[-1]['cost_s']:.1f} s"
            )
    long = pd.concat(frames, ignore_index=True)
    first = ["plant", *Config(1, (1,)).columns(5e-5)]
    long = long[first + ["scenario", "segment", "metric", "value"]]
    out.mkdir(parents=True, exist_ok=True)
    long.to_parquet(out / "expert_study.parquet", index=False)

    doc = {
        "command": "python -m bench.expert_study"
        + (" --quick" if quick else "")
        + (f" --plants {' '.join(plants)}" if plants and not quick else "")
        + (f" --match {match}" if match else ""),
        "rule": RULE_TEXT,
        "rule_tolerances": RULE,
        "metric_options": METRIC_OPTIONS,
        "ops_per_node_count": OPS_DOC,
        "timing_method": (
            f"closed-loop states of paper_normal ({300 if quick else N_STATES} of its samples, evenly "
            "spaced); C: time_decisions (clocked inside C, cc -O2), median of repeats, states and inner "
            f"repeats chosen so one measurement takes ~{C_TARGET_S}-{C_MAX_S} s; numpy: one "
            "LongHorizonMPC.enumerate over all the states at once, median of 3 repeats (2 where one call "
            f"takes over {NUMPY_SLOW_S:g} s)"
        ),
        "scenarios": [s.name for s in scs],
        "plants": {},
    }
    for plant_name in plants:
        cfgs = sorted((r for r in rows if r["plant"] == plant_name), key=lambda r: r["c_bnb_ns"])
        reg = [r for r in cfgs if r["regulates"]]
        doc["plants"][plant_name] = {
            "model": PLANTS[plant_name],
            "configs": cfgs,
            "cheapest_regulating": _summary(reg[0]) if reg else None,
            "n_configs": len(cfgs),
            "n_regulating": len(reg),
            "sensitivity": sensitivity(cfgs, checks, plant_name),
            "segments": segment_summary(
                checks, plant_name, [r["config"] for r in cfgs if r["expert"] == "mpc_long"]
            ),
        }
    fig = out / "figures" / "expert_pareto.png"
    pareto_figure(doc, fig)
    doc["runtime_s"] = time.perf_counter() - t_start
    doc["load_before"], doc["load_after"] = load_before, load()
    doc["environment"] = _environment()
    (out / "expert_study.json").write_text(json.dumps(_clean(doc), indent=1))
    (out / "expert_study.md").write_text(markdown(doc))
    log(f"wrote {out}/expert_study.{{parquet,json,md}} and {fig}; total {doc['runtime_s']:.0f} s")
    return doc


#: Relaxed tolerances for the sensitivity of the verdict (the rule itself is RULE).
SENSITIVITY_SSE_V = (0.1, 0.15, 0.2, 0.5)
SENSITIVITY_SETTLING_S = (0.1, 0.15, 0.2)


def sensitivity(rows: list[dict], checks: dict, plant: str) -> list[dict]:
    """How the verdict moves with the tolerances (peak <= 40 A kept): per (|sse| tolerance,
    settling tolerance) the long-horizon configs that would regulate, and the cheapest of them."""
    out = []
    for sse_tol in SENSITIVITY_SSE_V:
        for st_tol in SENSITIVITY_SETTLING_S:
            ok = []
            for r in rows:
                if r["expert"] != "mpc_long":
                    continue
                c = checks[(plant, r["config"])]
                if bool(((c["abs_sse_v"] <= sse_tol) & (c["settling_s"] <= st_tol) & c["peak_ok"]).all()):
                    ok.append(r)
            best = min(ok, key=lambda r: r["c_bnb_ns"]) if ok else None
            out.append(
                {
                    "abs_sse_tol_v": sse_tol,
                    "settling_tol_s": st_tol,
                    "n_regulating": len(ok),
                    "cheapest": None if best is None else best["config"],
                    "cheapest_c_bnb_ns": None if best is None else best["c_bnb_ns"],
                    "cheapest_settling_s": None if best is None else best["worst_settling_s"],
                    "cheapest_abs_sse_v": None if best is None else best["worst_abs_sse_v"],
                }
            )
    return out


def _summary(r: dict) -> dict:
    keys = (
        "config",
        "horizon",
        "blocking",
        "span_ms",
        "weight_by_length",
        "w_i",
        "w_sw",
        "worst_abs_sse_v",
        "worst_settling_s",
        "worst_overshoot_pct",
        "worst_ripple_pp_v",
        "worst_peak_il_a",
        "nodes_bnb",
        "c_bnb_ns",
        "c_enumerate_ns",
        "numpy_ns",
        "ops_bnb",
    )
    return {k: r[k] for k in keys}


def _environment() -> dict:
    try:
        from . import git_commit
        from .run import environment

        return {**environment(), "commit": git_commit()}
    except Exception as exc:  # noqa: BLE001 - informative only
        return {"error": repr(exc)}


def _clean(x):
    """JSON-safe: NaN -> null, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


# ---------------------------------------------------------------------------------------------
# Figure
# ---------------------------------------------------------------------------------------------
def pareto_front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Non-dominated (cost, settling) points, both minimised, sorted by cost (NaN settling out)."""
    pts = sorted((c, s) for c, s in points if math.isfinite(s) and math.isfinite(c))
    front, best = [], math.inf
    for c, s in pts:
        if s < best:
            front.append((c, s))
            best = s
    return front


def pareto_figure(doc: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    names = list(doc["plants"])
    fig, axes = plt.subplots(1, len(names), figsize=(6.4 * len(names), 5.4), squeeze=False)
    patterns = sorted(
        {r["blocking"] for p in names for r in doc["plants"][p]["configs"] if r["expert"] == "mpc_long"},
        key=lambda b: [int(x) for x in b.split("-")],
    )
    colors = {b: plt.cm.tab10(k % 10) for k, b in enumerate(patterns)}
    for ax, name in zip(axes[0], names):
        rows = doc["plants"][name]["configs"]
        finite = [r["worst_settling_s"] * 1e3 for r in rows if math.isfinite(r["worst_settling_s"])]
        top = 1.12 * max([GOAL_SETTLING_S * 1e3 * 1.5, *finite])
        for r in rows:
            x = r["c_bnb_ns"]
            never = not math.isfinite(r["worst_settling_s"])
            y = top if never else r["worst_settling_s"] * 1e3
            if r["expert"] != "mpc_long":
                ax.scatter(
                    x, y, marker="*", s=260, c="k" if r["regulates"] else "none", edgecolors="k", zorder=5
                )
                ax.annotate(
                    "N = 1 current reference" + (" (never settles)" if never else ""),
                    (x, y),
                    xytext=(8, -14),
                    textcoords="offset points",
                    fontsize=8,
                )
                continue
            col = colors[r["blocking"]]
            ax.scatter(
                x,
                y,
                marker="^" if never else "o",
                s=30 + 4 * r["horizon"],
                facecolors=col if r["regulates"] else "none",
                edgecolors=col,
                linewidths=1.2,
                alpha=0.9,
            )
        front = pareto_front(
            [(r["c_bnb_ns"], r["worst_settling_s"] * 1e3) for r in rows if r["expert"] == "mpc_long"]
        )
        if front:
            xs, ys = zip(*front)
            x_end = max(r["c_bnb_ns"] for r in rows) * 1.3
            ax.step([*xs, x_end], [*ys, ys[-1]], where="post", color="0.3", lw=1.2, ls="--", zorder=4)
        ax.axhline(GOAL_SETTLING_S * 1e3, color="r", lw=1)
        ax.axhline(top, color="0.6", lw=0.6, ls=":")
        ax.text(
            0.01,
            top,
            "never settles (triangles)",
            transform=ax.get_yaxis_transform(),
            va="bottom",
            fontsize=8,
            color="0.3",
        )
        ax.set_xscale("log")
        ax.set_ylim(0, top * 1.06)
        ax.set_xlabel("C branch and bound, ns per decision (log)")
        ax.set_ylabel("worst-case settling time (ms)")
        n_reg = doc["plants"][name]["n_regulating"]
        ax.set_title(f"{PLANT_LABEL.get(name, name)}: {n_reg} of {len(rows)} regulate (filled)")
        ax.grid(True, which="both", alpha=0.25)
    handles = [
        Line2D([], [], ls="none", marker="o", mfc="none", mec=colors[b], label=f"blocking [{b}]")
        for b in patterns
    ]
    handles += [
        Line2D([], [], ls="none", marker="o", mfc="0.4", mec="0.4", label="regulates (filled)"),
        Line2D([], [], ls="none", marker="^", mfc="none", mec="0.4", label="never settles (top edge)"),
        Line2D([], [], ls="none", marker="*", ms=12, mfc="none", mec="k", label="N = 1 current reference"),
        Line2D([], [], color="0.3", ls="--", label="Pareto front of the long-horizon configs"),
        Line2D([], [], color="r", label="goal: settling 100 ms"),
    ]
    ncol = 3 * len(names)
    rows_legend = math.ceil(len(handles) / ncol)
    fig.legend(handles=handles, loc="lower center", ncol=ncol, fontsize=7, frameon=False)
    fig.suptitle("Long-horizon MPC: C decision cost vs worst-case settling (marker size ~ N)", fontsize=10)
    fig.tight_layout(rect=(0, 0.045 * rows_legend + 0.01, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------------
def _fmt_ms(s) -> str:
    return "never" if s is None or not math.isfinite(s) else f"{s * 1e3:.1f}"


def _g(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "NaN"
    return f"{x:.{digits}g}"


COLUMNS = (
    "config",
    "N",
    "blocking",
    "cost ends",
    "w_i / w_sw",
    "span ms",
    "2^N",
    "max abs sse V",
    "max settle ms",
    "max overshoot %",
    "max ripple V",
    "mean fsw kHz",
    "max peak A",
    "nodes bnb",
    "nodes enum",
    "C bnb ns",
    "C enum ns",
    "numpy ns",
    "ns/node bnb",
    "ops/dec bnb",
    "regulates",
    "fails on",
)


def table_row(r: dict) -> list[str]:
    ends = "length-weighted" if r["weight_by_length"] else "block ends"
    if r["expert"] != "mpc_long":
        ends = "current ref."
    wi = (
        f"{r['w_i']:g}"
        + (" ff" if r["load_feedforward"] else "")
        + (" (w_v 0)" if r["w_v"] == 0 else "")
        + (f", w_sw {r['w_sw']:g}" if r.get("w_sw") else "")
    )
    return [
        f"`{r['config']}`",
        str(r["horizon"]),
        r["blocking"],
        ends,
        wi,
        f"{r['span_ms']:.2f}",
        str(r["n_sequences"]),
        _g(r["worst_abs_sse_v"]),
        _fmt_ms(r["worst_settling_s"]),
        _g(r["worst_overshoot_pct"]),
        _g(r["worst_ripple_pp_v"]),
        _g(r["mean_switching_freq_hz"] / 1e3),
        _g(r["worst_peak_il_a"], 6),
        f"{r['nodes_bnb']:.0f}",
        f"{r['nodes_enumerate']:.0f}",
        f"{r['c_bnb_ns']:.0f}",
        f"{r['c_enumerate_ns']:.0f}",
        f"{r['numpy_ns']:.0f}",
        _g(r["c_bnb_ns"] / r["nodes_bnb"] if r["nodes_bnb"] else float("nan")),
        f"{r['ops_bnb']:.0f}",
        "**yes**" if r["regulates"] else "no",
        _short_segments(r["failing_segments"]),
    ]


SCENARIO_SHORT = {"paper_normal": "nrm", "paper_load_disconnect": "dis", "paper_load_double": "dbl"}


def _short_segments(segs: list[str]) -> str:
    """'paper_load_disconnect/1' -> 'dis/1' (scenario abbreviations in the md's column note)."""
    out = []
    for sg in segs:
        sc, _, k = sg.rpartition("/")
        out.append(f"{SCENARIO_SHORT.get(sc, sc)}/{k}")
    return " ".join(out) if out else "-"


def _share(rows, pred) -> str:
    sel = [r for r in rows if pred(r)]
    return f"{sum(r['regulates'] for r in sel)} of {len(sel)}"


def findings(name: str, p: dict) -> str:
    """One paragraph of what the numbers show (every figure in it computed here)."""
    rows = p["configs"]
    long = [r for r in rows if r["expert"] == "mpc_long"]
    ref = next((r for r in rows if r["expert"] != "mpc_long"), None)
    reg = [r for r in long if r["regulates"]]
    s = [f"{len(reg)} of {len(long)} long-horizon configurations regulate."]
    if long:
        s.append(
            "Regulating by cost weighting: length-weighted "
            f"{_share(long, lambda r: r['weight_by_length'] and not r['w_i'])}, block ends "
            f"{_share(long, lambda r: not r['weight_by_length'] and not r['w_i'])} (voltage cost); with the "
            f"current term {_share(long, lambda r: r['w_i'] > 0)}."
        )
        pats = sorted({r["blocking"] for r in long}, key=lambda b: [int(x) for x in b.split("-")])
        s.append(
            "By blocking: "
            + ", ".join(f"[{b}] {_share(long, lambda r, b=b: r['blocking'] == b)}" for b in pats)
            + "."
        )
        ns = sorted({r["horizon"] for r in long})
        s.append(
            "By N: "
            + ", ".join(f"N = {n} {_share(long, lambda r, n=n: r['horizon'] == n)}" for n in ns)
            + "."
        )
        fails = {
            "|sse| > 0.1 V": sum(r["fails_sse"] > 0 for r in long),
            "settling > 0.1 s or never": sum(r["fails_settling"] > 0 for r in long),
            "peak > 40 A": sum(r["fails_peak"] > 0 for r in long),
        }
        s.append(
            "Of the configurations, these fail each criterion on at least one segment: "
            + ", ".join(f"{k}: {v}" for k, v in fails.items())
            + f"; {sum(r['diverged'] for r in long)} diverge (|v| > 1000 V) somewhere."
        )
    if reg:
        c = min(reg, key=lambda r: r["c_bnb_ns"])
        f = min(reg, key=lambda r: r["worst_settling_s"])
        s.append(
            f"The cheapest that regulates is `{c['config']}` (span {c['span_ms']:.2f} ms): "
            f"{c['c_bnb_ns']:.0f} ns and {c['nodes_bnb']:.0f} nodes per decision in C (bnb), "
            f"settling {_fmt_ms(c['worst_settling_s'])} ms, |sse| <= {_g(c['worst_abs_sse_v'])} V, "
            f"peak {_g(c['worst_peak_il_a'], 6)} A; the fastest-settling is `{f['config']}` "
            f"({_fmt_ms(f['worst_settling_s'])} ms, {f['c_bnb_ns']:.0f} ns)."
        )
        spans = [r["span_ms"] for r in reg]
        s.append(f"Regulating spans range {min(spans):.2f}-{max(spans):.2f} ms.")
    else:
        segs = p.get("segments") or []
        never = [q["segment"] for q in segs if q["n_pass"] == 0]
        if segs:
            s.append(
                f"Segments that no configuration passes: {len(never)} of {len(segs)}"
                + (f" ({', '.join(never)})" if never else "")
                + "."
            )
        div = [q for q in segs if q["n_diverged"]]
        if div:
            s.append(
                "Configurations diverging per segment: "
                + ", ".join(f"{q['segment']}: {q['n_diverged']}" for q in div)
                + "."
            )
        fin = [r for r in long if math.isfinite(r["worst_abs_sse_v"])]
        if fin:
            b = min(fin, key=lambda r: r["worst_abs_sse_v"])
            s.append(
                f"The smallest worst-case |sse| among runs that never diverge is {_g(b['worst_abs_sse_v'])} V "
                f"(`{b['config']}`)."
            )
    one = sorted((r for r in long if len(r["failed_criteria"]) == 1), key=lambda r: r["c_bnb_ns"])
    if one and not reg:
        s.append(
            f"{plural(len(one), 'configuration')} fail{'s' if len(one) == 1 else ''} a single criterion only; the cheapest: "
            + "; ".join(
                f"`{r['config']}` ({r['c_bnb_ns']:.0f} ns; {r['failed_criteria'][0]} on "
                f"{', '.join(_short_segments(r['failing_segments']).split())}: |sse| <= {_g(r['worst_abs_sse_v'])} V, "
                f"settling {_fmt_ms(r['worst_settling_s'])} ms)"
                for r in one[:4]
            )
            + "."
        )
    elif not reg and long:
        n_fail = min(len(r["failing_segments"]) for r in long)
        s.append(
            f"Every configuration fails at least two criteria, and at least {plural(n_fail, 'segment')}."
        )
    if ref is not None:
        s.append(
            f"The N = 1 current-reference expert: {ref['c_bnb_ns']:.0f} ns per decision, settling "
            f"{_fmt_ms(ref['worst_settling_s'])} ms, |sse| {_g(ref['worst_abs_sse_v'])} V, peak "
            f"{_g(ref['worst_peak_il_a'], 4)} A, ripple {_g(ref['worst_ripple_pp_v'])} V: "
            f"{'regulates' if ref['regulates'] else 'does not regulate'} by the rule."
        )
        if reg:
            c = min(reg, key=lambda r: r["c_bnb_ns"])
            s.append(
                f"The cheapest regulating long-horizon configuration costs {c['c_bnb_ns'] / ref['c_bnb_ns']:.0f}x its C time."
            )
    return " ".join(s)


def markdown(doc: dict) -> str:
    env = doc.get("environment", {})
    lines = [
        "# Expert study: long-horizon MPC, span x blocking x cost",
        "",
        f"`{doc['command']}`: {doc.get('runtime_s', float('nan')):.0f} s, commit {env.get('commit', '?')}, "
        f"{env.get('cpu', '?')} ({env.get('cpu_count', '?')} CPUs), numpy {env.get('numpy', '?')}. "
        f"Load average before {doc.get('load_before')}, after {doc.get('load_after')} "
        "(shared cores: timings are inflated and noisy; compare within a table).",
        "",
        f"Scenarios: {', '.join(doc['scenarios'])}; closed loop with `search: bnb`, i_limit_a 40 A "
        "(the N = 1 reference: none, as MPC). Metrics: band 2 %, steady window 10 ms.",
        "",
        f"**Rule.** {doc['rule']}. Worst cases below are over all those segments (settling "
        "'never' = outside the band at a segment's end).",
        "",
        f"**Decision cost.** {doc['timing_method']}. nodes = successor states computed per "
        "decision (mean over the states); enumerate visits all 2^(N+1) - 2.",
        "",
        f"**Operations per decision** = nodes x ops per node, with {doc['ops_per_node_count']}.",
        "",
        "![Pareto](figures/expert_pareto.png)",
        "",
        "Figure: one panel per plant; x = C bnb ns per decision (log), y = worst-case settling "
        "time; the Pareto front (step line) is over the long-horizon configurations (the N = 1 "
        "reference is shown apart: it is the cheapest point by far).",
        "",
    ]
    for name, p in doc["plants"].items():
        lines += [f"## {PLANT_LABEL.get(name, name)} (`{name}`)", ""]
        c = p["cheapest_regulating"]
        if c:
            lines.append(
                f"**Cheapest regulating:** `{c['config']}` — C bnb {c['c_bnb_ns']:.0f} ns/decision "
                f"({c['nodes_bnb']:.0f} nodes, ~{c['ops_bnb']:.0f} ops), settling "
                f"{_fmt_ms(c['worst_settling_s'])} ms, |sse| <= {_g(c['worst_abs_sse_v'])} V, peak "
                f"{_g(c['worst_peak_il_a'], 6)} A, ripple {_g(c['worst_ripple_pp_v'])} V."
            )
        else:
            lines.append("**Cheapest regulating:** none — no configuration tried meets the rule.")
        lines += ["", findings(name, p), ""]
        segs = p.get("segments") or []
        if segs:
            lines += [
                "Per segment, over the long-horizon configurations (pass = all three criteria there):",
                "",
                "| segment | pass | pass sse | pass settling | settle at all | diverge | best abs sse V (config) | best settling ms (config) |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for q in segs:
                b_sse = (
                    f"{_g(q['best_abs_sse_v'])} (`{q['best_abs_sse_config']}`)"
                    if q["best_abs_sse_config"]
                    else "-"
                )
                b_st = (
                    f"{_fmt_ms(q['best_settling_s'])} (`{q['best_settling_config']}`)"
                    if q["best_settling_config"]
                    else "never"
                )
                lines.append(
                    f"| {q['segment']} | {q['n_pass']} | {q['n_pass_sse']} | {q['n_pass_settling']} | "
                    f"{q['n_settle']} | {q['n_diverged']} | {b_sse} | {b_st} |"
                )
            lines.append("")
        sens = p.get("sensitivity") or []
        if sens:
            lines += [
                "Sensitivity of the verdict to the tolerances (peak <= 40 A kept; long-horizon "
                "configs only; the rule is the first row):",
                "",
                "| abs sse tol V | settling tol ms | regulating | cheapest | its C bnb ns | its settle ms | its abs sse V |",
                "|---|---|---|---|---|---|---|",
            ]
            for q in sens:
                lines.append(
                    f"| {q['abs_sse_tol_v']:g} | {q['settling_tol_s'] * 1e3:g} | {q['n_regulating']} | "
                    + (
                        f"`{q['cheapest']}` | {q['cheapest_c_bnb_ns']:.0f} | {_fmt_ms(q['cheapest_settling_s'])} | "
                        f"{_g(q['cheapest_abs_sse_v'])} |"
                        if q["cheapest"]
                        else "- | - | - | - |"
                    )
                )
            lines.append("")
        lines.append("| " + " | ".join(COLUMNS) + " |")
        lines.append("|" + "---|" * len(COLUMNS))
        for r in p["configs"]:
            lines.append("| " + " | ".join(table_row(r)) + " |")
        lines.append("")
    lines += [
        "Columns: worst case over all segments of the scenarios (fsw: mean); `cost ends`: the "
        "tracking cost at the block ends (the paper's) or weighted by block length; `ff`: load "
        "feedforward in i_ref; C ns: median of repeats; numpy ns: batched enumeration per state; "
        "`fails on`: the segments failing the rule (nrm = paper_normal, dis = paper_load_disconnect: "
        "0 start-up, 1 open circuit from 0.4 s, 2 20 ohm from 0.5 s, 3 10 ohm from 0.6 s; "
        "dbl = paper_load_double: 0 start-up, 1 10 ohm from 0.5 s).",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--quick", action="store_true", help="3 configs, 100 mF, two short scenarios")
    ap.add_argument("--plants", nargs="*", choices=list(PLANTS), default=None)
    ap.add_argument("--match", default=None, help="only the configs whose id contains this (e.g. _K)")
    args = ap.parse_args(argv)
    doc = run_study(
        args.out, quick=args.quick, plants=args.plants, log=lambda s: print(s, flush=True), match=args.match
    )
    print(f"total run time {doc['runtime_s']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
