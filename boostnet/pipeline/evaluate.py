"""evaluate: every controller of ``evaluate.controllers`` on every scenario of ``evaluate.scenarios``.

Writes ``evaluate/traces.parquet`` (long form, full resolution), ``evaluate/metrics.parquet``
(long form: controller, scenario, segment, metric, value), ``evaluate/meta.json`` and, with
``evaluate.literal_check``, ``evaluate/paper_literal.json`` (eq. (6) as printed on paper_normal).
Runs that diverge are recorded (metric ``diverged`` = 1), not raised.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pandas as pd

import boostnet
from boostnet import artifact_io
from boostnet.controllers import make_expert
from boostnet.errors import ConfigError
from boostnet.scenario import PAPER_SCENARIOS, load_scenario, resolve_scenario_path
from boostnet.simulation import simulate
from boostnet.text import plural

from . import settings
from .config import experiment_config
from .lineage import StageRun
from .paths import ROOT, SCENARIO_DIR, data_dir
from .registry import ANN_CONTROLLERS, make_controller, network_folder, user_source


def scenario_sha256(ref: str) -> str:
    """The sha256 of a scenario file's bytes: what identifies a shipped scenario (not its name)."""
    return artifact_io.file_sha256(resolve_scenario_path(ref, SCENARIO_DIR, ROOT))


REPLICATE_METRICS = ("settling_time_s", "steady_state_error_v", "overshoot_pct", "mpc_agreement", "diverged")


def replicate_metrics(stage, st, names, scenarios, plant, seed, ev) -> pd.DataFrame | None:
    """Every restart network of the train stage (``train/<model>/restarts/<seed>/``) in closed loop
    on the first paper scenario evaluated: how much the closed loop depends on the initialisation.
    Long form: model, seed, segment, metric, value. None when there is nothing to run."""
    from boostnet.controllers.ann import ANNController, NetworkBatch

    sc = next((s for s in scenarios if s.name in PAPER_SCENARIOS), None)
    models = [
        ANN_CONTROLLERS[n] for n in names if n in ANN_CONTROLLERS and network_folder(n, st)[1] == "train"
    ]
    if sc is None or not models:
        return None
    rows = []
    options = metric_options(st)
    for m in models:
        seeds = sorted(
            {r.split("/")[3] for r in stage.meta("train")["outputs"] if r.startswith(f"train/{m}/restarts/")},
            key=int,
        )
        nets = [stage.network(f"train/{m}/restarts/{s}", "train") for s in seeds]
        features = [meta["features"] for _, meta in nets]
        # One batched run, a row per restart (rows are independent: the same bits as one run each),
        # unless the restarts differ in inputs or the scenario's noise would be drawn for the batch.
        if sc.noise or any(f != features[0] for f in features):
            groups = [
                ([k], ANNController(a, f, name=f"ann_{m}"))
                for k, ((a, _), f) in enumerate(zip(nets, features))
            ]
        else:
            groups = [
                (list(range(len(nets))), NetworkBatch([a for a, _ in nets], features[0], 1, name=f"ann_{m}"))
            ]
        for ks, ctrl in groups:
            res = simulate(
                [sc] * len(ks),
                ctrl,
                plant,
                shadow=make_expert(asdict(st.expert)),
                seed=seed,
                on_diverge="record",
                diverge_v=float(ev.diverge_v),
            )
            for b, k in enumerate(ks):
                met = res.metrics(b, pwm=ctrl.pwm, **options)
                met = met[met["metric"].isin(REPLICATE_METRICS)]
                rows.append(
                    met.assign(model=m, seed=int(seeds[k]))[
                        ["model", "seed", "scenario", "segment", "metric", "value"]
                    ]
                )
    return pd.concat(rows, ignore_index=True) if rows else None


def literal_run(sc, horizon: int, st, plant: dict) -> dict:
    """Eq. (6) as the text describes it (voltage-only cost) with full enumeration over N periods.
    N > 1 runs the long-horizon MPC's C search without blocking, which takes the enumeration MPC's
    decisions exactly (tests/test_mpc_long.py), in a fraction of numpy's time."""
    from boostnet.controllers import LongHorizonMPC

    lit_cfg = dict(asdict(st.expert), cost="paper_literal", horizon=1)
    if horizon == 1:
        ctrl = make_expert(lit_cfg)
    else:
        ctrl = LongHorizonMPC(horizon=horizon, blocking=[1], w_v=1.0, w_i=0.0, i_limit_a=None, search="bnb")
    res = simulate([sc], ctrl, plant, on_diverge="record")
    v = res.vc_v[:, 0]
    return {
        "scenario": sc.name,
        "cost": "paper_literal",
        "horizon": horizon,
        "span_ms": 1e3 * horizon / float(plant["fs_hz"]),
        "switch_on_share": float(np.mean(res.s[:, 0])),
        "vc_max_v": float(np.max(v)),
        "vc_final_v": float(np.mean(v[-200:])),
        "vin_v": sc.vin_v.value[0],
        "vref_v": sc.vref_v.value[0],
        "boosted": bool(np.mean(v[-200:]) > sc.vin_v.value[0] + 1.0),
    }


def literal_long_run(sc, st, plant: dict, ev) -> dict:
    """Eq. (6) over the long expert's own span: its blocking and weighting with the voltage term
    alone (w_i = w_sw = 0), on paper_normal; metrics of the start-up segment."""
    cfg = dict(asdict(st.expert), w_v=1.0, w_i=0.0, w_sw=0.0)
    ctrl = make_expert(cfg)
    res = simulate([sc], ctrl, plant, on_diverge="record")
    met = res.metrics(
        pwm=False,
        band=float(ev.band),
        steady_window_s=float(ev.steady_window_s),
        osc_window_s=float(ev.osc_window_s),
        diverge_v=float(ev.diverge_v),
    )
    seg0 = {r.metric: float(r.value) for r in met[met["segment"] == 0].itertuples()}
    return {
        "scenario": sc.name,
        "cost": "voltage only (eq. (6)), the expert's blocking and weighting",
        "horizon": ctrl.horizon,
        "blocking": list(ctrl.blocking),
        "weight_by_length": ctrl.weight_by_length,
        "span_ms": 1e3 * ctrl.span_s(1.0 / float(plant["fs_hz"])),
        "steady_state_error_v": seg0.get("steady_state_error_v"),
        "settling_time_s": seg0.get("settling_time_s"),
        "peak_il_a": seg0.get("peak_il_a"),
        "vc_final_v": float(np.mean(res.vc_v[-200:, 0])),
    }


def unregulated(metrics: pd.DataFrame, scenarios, band: float) -> list[str]:
    """'controller on scenario' for every run with a segment whose steady-state error lies outside
    the settling band (|error| > band x the segment's Vref), or is NaN (a diverged run)."""
    vref = {}
    for sc in scenarios:
        starts = [0.0, *sc.event_times()]
        vref.update({(sc.name, g): float(sc.vref_v.at(t0)) for g, t0 in enumerate(starts)})
    m = metrics[metrics["metric"] == "steady_state_error_v"]
    out = []
    for (c, s), d in m.groupby(["controller", "scenario"], sort=False):
        lim = np.array([band * abs(vref.get((s, int(g)), np.nan)) for g in d["segment"]])
        if not np.all(np.abs(d["value"].to_numpy()) <= lim):
            out.append(f"{c} on {s}")
    return out


def closed_loop(ctrl, scenarios, st: settings.Settings, *, progress: bool = False):
    """One controller on every scenario as the evaluate stage runs it: (RunResult, long-form metrics).

    ANN controllers run with the expert as a shadow (``mpc_agreement``); the metrics take the
    evaluate section's band, steady window and divergence threshold. Also what
    :mod:`boostnet.trial` runs, so a quick try gives the stage's numbers."""
    ev = st.evaluate
    shadow = make_expert(asdict(st.expert)) if ctrl.name in ANN_CONTROLLERS else None
    res = simulate(
        scenarios,
        ctrl,
        asdict(st.plant),
        shadow=shadow,
        seed=st.seed,
        on_diverge="record",
        diverge_v=float(ev.diverge_v),
        progress=progress,
    )
    # failed_to_boost (eq. (6) as printed): segment 0 ends below Vin + 1 V (or diverged).
    met = res.metrics(pwm=ctrl.pwm, **metric_options(st), failed_to_boost=True)
    if shadow is not None and hasattr(shadow, "first_move_costs"):
        met = pd.concat([met, cost_gap_rows(res, shadow, st)], ignore_index=True)
    return res, met


def cost_gap_rows(res, expert, st: settings.Settings) -> pd.DataFrame:
    """Per segment: ``cost_gap``, the expert's own cost of the controller's decision minus that of its
    own decision (the best sequence starting with each), averaged over the visited states, and
    ``cost_gap_rel``, that mean over the mean cost of the expert's decision. A diagnostic of "how much
    worse by the expert's measure" beside decision agreement: 0 where they agree, and small where a
    chattering expert was nearly indifferent. Resistive scenarios only (NaN rows elsewhere)."""
    from boostnet.controllers.base import ControlContext
    from boostnet.metrics import segment_bounds
    from boostnet.plant import PlantParams

    rows = []
    p = st.plant
    for b, sc in enumerate(res.scenarios):
        n = res.samples(b)
        bounds = segment_bounds(res.t_s[:n], sc.event_times())
        ok = np.isfinite(res.vc_meas_v[:n, b]) & np.isfinite(res.decision[:n, b])
        if sc.zip_load or sc.source is not None or not ok.any():
            rows += [
                {"scenario": sc.name, "segment": g, "metric": m, "value": np.nan}
                for g in range(len(bounds))
                for m in GAP
            ]
            continue
        k = np.flatnonzero(ok)
        load = res.load_ohm[k, b]
        g_s = np.where(np.isinf(load), 0.0, 1.0 / load)
        model = PlantParams.broadcast(k.size, p.l_h, p.c_f, p.rl_ohm)
        ctx = ControlContext.at(model, g_s, res.vin_v[k, b].copy(), 1.0 / float(p.fs_hz))
        J = expert.first_move_costs(res.vc_meas_v[k, b], res.il_meas_a[k, b], res.vref_v[k, b], ctx)
        cols = np.arange(k.size)
        mine = J[cols, res.decision[k, b].astype(int)]
        theirs = J[cols, res.shadow_decision[k, b].astype(int)]
        for g, (a, z) in enumerate(bounds):
            sel = (k >= a) & (k < z)
            gap = mine[sel] - theirs[sel]
            fin = np.isfinite(gap)
            mean = float(gap[fin].mean()) if fin.any() else np.nan
            base = float(theirs[sel][fin].mean()) if fin.any() else np.nan
            rows += [
                {"scenario": sc.name, "segment": g, "metric": "cost_gap", "value": mean},
                {
                    "scenario": sc.name,
                    "segment": g,
                    "metric": "cost_gap_rel",
                    "value": mean / base if base > 0 else np.nan,
                },
            ]
    out = pd.DataFrame(rows).assign(controller=res.controller)
    return out[["controller", "scenario", "segment", "metric", "value"]]


GAP = ("cost_gap", "cost_gap_rel")


def metric_options(st: settings.Settings) -> dict:
    """The metric options of the evaluate section (band, steady window, divergence threshold): what
    every closed loop of the pipeline is measured with, the selection's validation runs included."""
    ev = st.evaluate
    return {
        "band": float(ev.band),
        "steady_window_s": float(ev.steady_window_s),
        "osc_window_s": float(ev.osc_window_s),
        "diverge_v": float(ev.diverge_v),
    }


def load_scenarios(st: settings.Settings, refs) -> list:
    """The scenarios ``refs`` names, each drawn with the config's seed (as evaluate loads them)."""
    return [
        load_scenario(s, SCENARIO_DIR, ROOT, rng=np.random.default_rng(st.seed), default_vin_v=st.plant.vin_v)
        for s in refs
    ]


def run(cfg) -> dict:
    st = settings.load(cfg)
    seed, ev = st.seed, st.evaluate
    plant = asdict(st.plant)
    names = list(ev.controllers)
    scenarios = load_scenarios(st, ev.scenarios)
    if len({s.name for s in scenarios}) != len(scenarios):
        raise ConfigError("evaluate.scenarios", list(ev.scenarios), "scenarios with distinct names")
    stage = StageRun(cfg, "evaluate")
    for name in names:
        if name in ANN_CONTROLLERS and network_folder(name, st)[0].startswith("dagger/"):
            print(f"evaluate: {name} is the DAgger network (general.controller_source=dagger)")
    controllers = [make_controller(n, st, stage) for n in names]  # every input read before any work
    traces, metrics, summary = [], [], {}
    for ctrl in controllers:
        res, met = closed_loop(ctrl, scenarios, st, progress=bool(ev.progress))
        traces.append(res.traces())
        metrics.append(met)
        summary[ctrl.name] = {sc.name: bool(res.diverged[b]) for b, sc in enumerate(scenarios)}
    replicates = replicate_metrics(stage, st, names, scenarios, plant, seed, ev)
    traces_df = pd.concat(traces, ignore_index=True)
    metrics_df = pd.concat(metrics, ignore_index=True)[
        ["controller", "scenario", "segment", "metric", "value"]
    ]
    literal = None
    if ev.literal_check:
        sc = load_scenario(PAPER_SCENARIOS[0], SCENARIO_DIR, ROOT, default_vin_v=plant["vin_v"])
        runs = [literal_run(sc, n, st, plant) for n in ev.literal_horizons]
        literal = {**runs[0], "by_horizon": runs}
        if st.expert.cost == "voltage":
            literal["long"] = literal_long_run(sc, st, plant, ev)
    meta = {
        "stage": "evaluate",
        "boostnet_version": boostnet.__version__,
        "seed": seed,
        "config": experiment_config(cfg),
        "diverged": summary,
        "scenarios": {s.name: s.to_dict() for s in scenarios},
        "scenario_sha256": {s.name: scenario_sha256(ref) for s, ref in zip(scenarios, ev.scenarios)},
    }
    user = {n: user_source(st.controllers.user[n]) for n in names if n in st.controllers.user}
    if user:  # your own controllers (controllers.<name> with _target_): which code made their rows
        meta["user_controllers"] = user
    with stage:
        artifact_io.write_parquet(traces_df, stage.out() / "traces.parquet")
        artifact_io.write_parquet(metrics_df, stage.out() / "metrics.parquet")
        if literal is not None:
            artifact_io.write_json(literal, stage.out() / "paper_literal.json")
        if replicates is not None:
            artifact_io.write_parquet(replicates, stage.out() / "replicates.parquet")
        meta = stage.commit(meta)
    out = data_dir(cfg) / "evaluate"
    n_div = sum(v for d in summary.values() for v in d.values())
    off = unregulated(metrics_df, scenarios, float(ev.band))
    off_txt = (
        f"; {plural(len(off), 'run')} end{'s' if len(off) == 1 else ''} a segment outside the ±{100 * float(ev.band):g} % band: "
        + ", ".join(off[:5])
        + (" ..." if len(off) > 5 else "")
        if off
        else ""
    )
    print(
        f"evaluate: {plural(len(controllers), 'controller')} x {plural(len(scenarios), 'scenario')} ({n_div} diverged{off_txt}) -> {out}"
    )
    return meta
