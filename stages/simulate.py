"""simulate: run the expert MPC in closed loop on the training scenario and log its decisions.

Writes ``simulate/samples.parquet`` (t_s, vref_v, vc_v, il_a, s_opt + load_ohm, vin_v),
``simulate/meta.json`` (deterministic) and ``simulate/timing.json`` (wall time; varies by run).
"""

from __future__ import annotations

import time

import hydra
import numpy as np
import pandas as pd
from omegaconf import DictConfig

import boostnet
from boostnet import io
from boostnet.controllers import make_expert
from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario
from boostnet.simulation import simulate

from ._common import ROOT, SCENARIO_DIR, check_seed, data_dir, experiment_config, lineage, one_line_errors, plant_model, to_dict


def samples_frame(res) -> pd.DataFrame:
    """The logged (reference, measured state) -> decision pairs of scenario 0 of a run."""
    n = res.n_steps[0] + 1
    return pd.DataFrame({
        "t_s": res.t_s[:n],
        "vref_v": res.vref_v[:n, 0],
        "vc_v": res.vc_meas_v[:n, 0],
        "il_a": res.il_meas_a[:n, 0],
        "s_opt": res.decision[:n, 0].astype(np.int64),
        "load_ohm": res.load_ohm[:n, 0],
        "vin_v": res.vin_v[:n, 0],
    })


def run(cfg: DictConfig) -> dict:
    seed = check_seed(cfg)
    model = plant_model(cfg)
    expert = make_expert(to_dict(cfg.expert))
    sc = load_scenario(cfg.simulate.scenario, SCENARIO_DIR, ROOT, rng=np.random.default_rng(seed),
                       default_vin_v=model["vin_v"])
    if cfg.simulate.duration_s is not None:
        dur = float(cfg.simulate.duration_s)
        if not dur > 0:
            raise ConfigError("simulate.duration_s", cfg.simulate.duration_s, "null or a number > 0")
        sc = sc.truncated(dur)
    t0 = time.perf_counter()
    res = simulate([sc], expert, model, seed=seed, progress=bool(cfg.simulate.progress))
    wall = time.perf_counter() - t0
    df = samples_frame(res)
    counts = df["s_opt"].value_counts().to_dict()
    meta = {
        "stage": "simulate",
        "boostnet_version": boostnet.__version__,
        "seed": seed,
        "config": experiment_config(cfg),
        "scenario": sc.to_dict(),
        "rows": len(df),
        "rows_per_class": {"0": int(counts.get(0, 0)), "1": int(counts.get(1, 0))},
        "units": {"t_s": "s", "vref_v": "V", "vc_v": "V", "il_a": "A", "s_opt": "1 = switch ON",
                  "load_ohm": "ohm", "vin_v": "V"},
    }
    out = data_dir(cfg) / "simulate"
    io.write_parquet(df, out / "samples.parquet")
    meta.update(lineage(cfg, inputs=[], outputs=[out / "samples.parquet"]))
    io.write_json(meta, out / "meta.json")  # last: it vouches for the files above
    io.write_json({"wall_time_s": wall, "periods": int(res.n_steps[0])}, out / "timing.json")
    print(f"simulate: {len(df)} samples ({meta['rows_per_class']['1']} switch-ON) -> {out} in {wall:.2f} s")
    return meta


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
