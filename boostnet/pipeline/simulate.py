"""simulate: run the expert MPC in closed loop on the training scenario and log its decisions.

Writes ``simulate/samples.parquet`` (t_s, vref_v, vc_v, il_a, s_opt + load_ohm, vin_v),
``simulate/meta.json`` (deterministic) and ``simulate/timing.json`` (wall time; varies by run).

``dataset=paper`` (default): the one ``simulate.scenario`` episode, as the paper; with
``simulate.episodes`` > 1, that many draws of its random loads (an ``episode`` column then numbers
them, and meta.json lists them under ``episodes``); ``simulate.stride`` keeps every stride-th
sample of each (default 1: every switching period). ``dataset=general``:
``dataset.episodes`` randomised episodes (boostnet.dataset) in one batched call, labelled by the
expert with each episode's true plant; samples.parquet then also has ``io_a`` (load current,
v / R_load), ``iff_a`` (v io / Vin, the expert's feed-forward current) and ``episode``, every
``dataset.stride``-th sample of each episode.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np
import pandas as pd

import boostnet
from boostnet import artifact_io, dataset
from boostnet.controllers import make_expert
from boostnet.errors import within
from boostnet.scenario import parse_scenario, read_scenario
from boostnet.simulation import simulate
from boostnet.text import plural

from . import settings
from .config import experiment_config
from .lineage import StageRun
from .paths import ROOT, SCENARIO_DIR, data_dir


def samples_frame(res, b: int = 0) -> pd.DataFrame:
    """The logged (reference, measured state) -> decision pairs of scenario ``b`` of a run."""
    n = res.n_steps[b] + 1
    return pd.DataFrame(
        {
            "t_s": res.t_s[:n],
            "vref_v": res.vref_v[:n, b],
            "vc_v": res.vc_meas_v[:n, b],
            "il_a": res.il_meas_a[:n, b],
            "s_opt": res.decision[:n, b].astype(np.int64),
            "load_ohm": res.load_ohm[:n, b],
            "vin_v": res.vin_v[:n, b],
        }
    )


UNITS = {
    "t_s": "s",
    "vref_v": "V",
    "vc_v": "V",
    "il_a": "A",
    "s_opt": "1 = switch ON",
    "load_ohm": "ohm",
    "vin_v": "V",
}
GENERAL_UNITS = {
    **UNITS,
    "t_s": "s (from the episode's start)",
    "io_a": "A (v / R_load)",
    "iff_a": "A (v io / Vin: input current of a lossless converter at the load)",
    "episode": "index into 'episodes'",
}


#: Extra episodes of the training scenario (fresh load draws) for the feature-set table, and the
#: stride over their samples (20 kHz neighbours are near-duplicates).
FEATURE_EPISODES, FEATURE_STRIDE = 8, 1


def feature_sets(raw: dict, st: settings.Settings, expert, plant: dict) -> dict:
    """Is the expert's decision a function of the network's inputs? Its labels on FEATURE_EPISODES
    episodes of the training scenario (each with its own load draws), leave-one-episode-out k-NN error
    per feature set (boostnet.learning.feature_sets): time neighbours cannot leak, and the loads of
    one episode recur, drawn afresh, in the others. ``raw``: the scenario file's mapping, as read
    for the training episodes."""
    from boostnet.dataset import load_features
    from boostnet.learning.feature_sets import knn_errors

    eps = []
    for e in range(FEATURE_EPISODES):
        sc = parse_scenario(raw, rng=np.random.default_rng([st.seed, 29, e]), default_vin_v=plant["vin_v"])
        if st.simulate.duration_s is not None:
            sc = sc.truncated(st.simulate.duration_s)
        eps.append(sc)
    res = simulate(eps, expert, plant, seed=st.seed)
    frames = [samples_frame(res, b).iloc[::FEATURE_STRIDE].assign(episode=b) for b in range(len(eps))]
    df = pd.concat(frames, ignore_index=True)
    df = df.assign(**dict(zip(("io_a", "iff_a"), load_features(df))))
    return knn_errors(df)


def _write(
    cfg,
    stage: StageRun,
    st: settings.Settings,
    df: pd.DataFrame,
    meta: dict,
    timing: dict,
    extra: dict | None = None,
):
    """samples.parquet, timing.json and meta.json (header, row counts, lineage), committed together."""
    counts = df["s_opt"].value_counts().to_dict()
    meta.update(
        stage="simulate",
        boostnet_version=boostnet.__version__,
        seed=st.seed,
        config=experiment_config(cfg),
        rows=len(df),
        rows_per_class={"0": int(counts.get(0, 0)), "1": int(counts.get(1, 0))},
    )
    with stage:
        artifact_io.write_parquet(df, stage.out() / "samples.parquet")
        artifact_io.write_json(timing, stage.out() / "timing.json")
        for name, obj in (extra or {}).items():
            artifact_io.write_json(obj, stage.out() / name)
        meta.update(stage.commit(meta))
    out = data_dir(cfg) / "simulate"
    return out


def run(cfg) -> dict:
    st = settings.load(cfg)
    stage = StageRun(cfg, "simulate")  # the data folder checked before any work
    if st.dataset["name"] == "general":
        return run_general(cfg, st, stage)
    seed = st.seed
    plant = asdict(st.plant)
    expert = make_expert(asdict(st.expert))
    # simulate.episodes draws of the scenario's random loads, one after the other from one stream:
    # the first is the paper's one episode whatever the count.
    rng = np.random.default_rng(seed)
    raw = read_scenario(st.simulate.scenario, SCENARIO_DIR, ROOT)  # once for every episode
    eps = []
    for _ in range(st.simulate.episodes):
        sc = parse_scenario(raw, rng=rng, default_vin_v=plant["vin_v"])
        eps.append(sc if st.simulate.duration_s is None else sc.truncated(st.simulate.duration_s))
    t0 = time.perf_counter()
    res = simulate(eps, expert, plant, seed=seed, progress=st.simulate.progress)
    wall = time.perf_counter() - t0
    every = st.simulate.stride
    if len(eps) == 1:
        df = samples_frame(res)
        df = df if every == 1 else df.iloc[::every].reset_index(drop=True)
        meta = {"scenario": eps[0].to_dict(), "units": UNITS}
    else:
        frames = [samples_frame(res, b).iloc[::every].assign(episode=b) for b in range(len(eps))]
        df = pd.concat(frames, ignore_index=True)
        units = {**UNITS, "t_s": GENERAL_UNITS["t_s"], "episode": GENERAL_UNITS["episode"]}
        meta = {"scenario": eps[0].to_dict(), "episodes": [sc.to_dict() for sc in eps], "units": units}
    timing = {"wall_time_s": wall, "periods": int(res.n_steps.sum())}
    fs = feature_sets(raw, st, make_expert(asdict(st.expert)), plant)
    out = _write(cfg, stage, st, df, meta, timing, {"feature_sets.json": fs})
    print(f"simulate: {len(df)} samples ({meta['rows_per_class']['1']} switch-ON) -> {out} in {wall:.2f} s")
    return meta


def general_spec(st: settings.Settings) -> dict:
    """The general dataset's settings; ``simulate.duration_s`` (if set) overrides the episode length."""
    spec = dict(st.dataset)
    if st.simulate.duration_s is not None:
        spec["duration_s"] = st.simulate.duration_s
    with within("dataset"):
        return dataset.check_spec(spec)


def run_general(cfg, st: settings.Settings, stage: StageRun) -> dict:
    """dataset=general: many seeded episodes, one batched simulate call (boostnet.dataset)."""
    seed = st.seed
    plant = asdict(st.plant)
    spec = general_spec(st)
    expert = make_expert(asdict(st.expert))
    episodes = dataset.draw_episodes(spec, plant, np.random.default_rng(seed))
    t0 = time.perf_counter()
    df, res = dataset.expert_rollouts(
        episodes,
        expert,
        plant,
        stride=spec["stride"],
        label_model=spec["label_model"],
        seed=seed,
        progress=st.simulate.progress,
    )
    wall = time.perf_counter() - t0
    disagreement = dataset.label_disagreement(episodes, expert, plant, seed=seed)
    table = dataset.episodes_table(episodes, plant)
    meta = {
        "dataset": spec,
        "scenario": {"name": f"general: {spec['episodes']} episodes", "duration_s": spec["duration_s"]},
        "episodes": [sc.to_dict() for sc in episodes],
        "episode_ranges": {
            c: [float(table[c].min()), float(table[c].max())]
            for c in table.columns
            if c not in ("episode", "name")
        },
        "episode_kinds": {
            k: sum(dataset.episode_kind(sc) == k for sc in episodes) for k in ("resistor", "cpl", "pulsed")
        },
        "label_model": spec["label_model"],
        "label_disagreement_true_vs_nominal": disagreement,
        "units": GENERAL_UNITS,
    }
    timing = {"wall_time_s": wall, "periods": int(res.n_steps.max()), "episodes": len(episodes)}
    from boostnet.learning.feature_sets import knn_errors

    out = _write(cfg, stage, st, df, meta, timing, {"feature_sets.json": knn_errors(df)})
    print(
        f"simulate: {len(df)} samples ({meta['rows_per_class']['1']} switch-ON) from {plural(len(episodes), 'episode')} "
        f"-> {out} in {wall:.2f} s"
    )
    return meta
