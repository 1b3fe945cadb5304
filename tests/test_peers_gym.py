"""boostnet in uppaal-gym's DCDCBoostConverter-v0 (issue #19 part 3): what boostnet assumes about it,
checked against the installed package, and the benchmark's quick run.

Skips, naming why, without gymnasium / uppaal-gym; fails instead with BOOSTNET_REQUIRE_PEERS=1.
"""

from __future__ import annotations

import importlib
import re

import numpy as np
import pytest
import yaml

from boostnet.controllers import make_expert
from boostnet.network import save_network

from .conftest import ROOT
from .test_envs import require


@pytest.fixture(scope="module")
def uppaal():
    require("gymnasium")
    require("uppaal_gym")
    return importlib.import_module("boostnet.envs.uppaal")


def test_the_plant_file_holds_the_environments_constants(uppaal):
    from uppaal_gym.envs.dcdc_boost import DCDCBoostConverterEnv

    e = DCDCBoostConverterEnv()
    plant = yaml.safe_load((ROOT / "conf" / "plant" / "uppaal_gym.yaml").read_text())
    assert (plant["l_h"], plant["rl_ohm"], plant["c_f"], plant["vin_v"]) == (e.L, e.RL, e.Co, e.vs)
    assert plant["fs_hz"] == e.scale and round(1 / e.h) == 10
    assert uppaal.OBS_MAP["vref_v"] == e.x2_ref and uppaal.OBS_MAP["vin_v"] == e.vs
    assert uppaal.SAFE_SET == {"vc_v": (e.x2_min, e.x2_max), "il_a": (e.x1_min, e.x1_max)}


def test_the_float32_euler_replica_is_the_environments_model(uppaal):
    env = uppaal.make(600)
    uppaal.seed_load_walk(env, 5)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    x = (np.float32(0.35), np.float32(15.0))
    worst, dcm = 0.0, 0
    for _ in range(600):
        a = int(rng.integers(2))
        obs, *_ = env.step(a)
        x = tuple(np.float32(v) for v in uppaal.euler_step(*x, obs[2], a, dtype=np.float32))
        dcm += x[0] == 0
        worst = max(worst, abs(x[0] - obs[0]), abs(x[1] - obs[1]))
    assert worst == 0.0 and dcm > 0  # bit for bit, discontinuous conduction included


def test_seed_load_walk_draws_what_np_random_seed_gives(uppaal):
    def loads(env, n=200):
        return [float(env.step(0)[0][2]) for _ in range(n)]

    env = uppaal.make(200)
    np.random.seed(11)
    env.reset(seed=11)
    plain = loads(env)
    env2 = uppaal.make(200)
    uppaal.seed_load_walk(env2, 11)
    env2.reset(seed=11)
    np.random.seed(0)  # the global generator no longer matters
    assert loads(env2) == plain and len(set(plain)) > 20 and 30 <= min(plain) and max(plain) <= 200


def test_boostnets_mpc_drives_the_environment_inside_its_safe_set(uppaal):
    import bench.bench_peers_gym as bp
    from boostnet.envs import ControllerPolicy

    policy = ControllerPolicy(make_expert(bp.expert_config()), "uppaal_gym", uppaal.OBS_MAP)
    env = uppaal.make(2000)
    uppaal.seed_load_walk(env, 1)
    obs, info = env.reset(seed=1)
    policy.reset()
    actions = []
    for _ in range(2000):
        actions.append(policy(obs, info))
        obs, _, term, trunc, info = env.step(actions[-1])
        assert not term
    assert trunc and 0.1 < np.mean(actions) < 0.5
    assert env.unwrapped.dist / 2000 < 0.2  # the random policy costs ~0.7 per step (bench)


def test_bench_quick_run_is_well_formed(uppaal, tmp_path, monkeypatch):
    import bench.bench_peers_gym as bp

    rng = np.random.default_rng(0)
    net = {
        "W1": rng.normal(size=(3, 3)),
        "b1": rng.normal(size=3),
        "W2": rng.normal(size=3),
        "b2": 0.0,
        "x_min": np.array([15.0, 14.0, 0.0]),
        "x_max": np.array([15.0, 16.0, 3.0]),
        "y_gain": 1.0,
        "y_offset": 0.0,
        "threshold": 0.0,
    }
    save_network(tmp_path / "br", net, {"model": "mlp", "features": ["vref_v", "vc_v", "il_a"]})
    monkeypatch.setattr(bp, "ANN_DIR", tmp_path / "br")
    result = bp.run(quick=True)
    assert set(result["policies"]) == {"mpc", "ann_br", "random", "hysteresis"}
    for p in result["policies"].values():
        assert p["episodes"] == 3 and p["steps"] == 300 and 1 <= p["length_min"] <= 300
        assert 0 <= p["violating_steps"] <= 900 and p["cost_mean"] > 0
    assert (
        result["policies"]["mpc"]["left_safe_set"] == 0 and result["policies"]["random"]["left_safe_set"] == 3
    )
    assert all(row[3] for row in result["facts"]["rows"]), result["facts"]["rows"]
    assert result["facts"]["registered_max_episode_steps"] == 120
    for d in result["drift"].values():
        assert d["replica32_vs_env_max"] == 0.0 and 0 < d["exact_vs_env"]["max_dv_v"] < 1.0
    lines = bp.markdown(result)
    rows = [line for line in lines if re.match(r"\| (mpc|ann_br|random|hysteresis) \| \d+ / 3 \|", line)]
    assert len(rows) == 4
    assert any(line.startswith("| mpc | exact vs env |") for line in lines)
