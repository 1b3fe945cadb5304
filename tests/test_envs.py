"""boostnet.envs: the plant as a Gymnasium environment, and controllers as policies (issue #19 part 3).

gymnasium is optional: these tests skip, naming why, where it is missing, and fail instead when
``BOOSTNET_REQUIRE_PEERS=1`` (CI installs the ``peers`` extra).
"""

from __future__ import annotations

import importlib
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from boostnet.controllers import MPC
from boostnet.controllers.ann import ANNController
from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario, parse_scenario
from boostnet.simulation import simulate

from .conftest import PAPER, ROOT, SCENARIO_DIR
from .test_pipeline_layer import CORE, import_graph

REQUIRE_VAR = "BOOSTNET_REQUIRE_PEERS"


def require(module: str):
    """``module`` imported; else a skip naming it (a failure with BOOSTNET_REQUIRE_PEERS=1)."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        why = f"{module} is not installed ({exc}); pip install -e '.[peers]'"
        if os.environ.get(REQUIRE_VAR) == "1":
            pytest.fail(f"{why} ({REQUIRE_VAR}=1 requires it)", pytrace=False)
        pytest.skip(why)


@pytest.fixture(scope="module")
def gym():
    return require("gymnasium")


@pytest.fixture(scope="module")
def envs(gym):
    return importlib.import_module("boostnet.envs")


# A short scenario with every kind of event, an open circuit, measurement noise.
EVENTS = {
    "name": "env_events",
    "duration_s": 0.05,
    "vref_v": [[0.0, 95.0], [0.02, 100.0]],
    "load_ohm": [[0.0, 20.0], [0.01, 40.0], [0.03, math.inf]],
    "vin_v": [[0.0, 70.0], [0.04, 65.0]],
    "initial": {"vc_v": 80.0, "il_a": 2.0},
    "noise": {"vc_v": 0.1, "il_a": 0.05},
}
EXACT_MAP = {  # the exact float64 measurement the environment reports in info
    "vref_v": "info.vref_v",
    "vc_v": "info.vc_meas_v",
    "il_a": "info.il_meas_a",
    "load_ohm": "info.load_ohm",
    "vin_v": "info.vin_v",
}


def random_ann(features=("vref_v", "vc_v", "il_a"), hidden=4, seed=0):
    rng = np.random.default_rng(seed)
    d = len(features)
    arrays = {
        "W1": rng.normal(size=(hidden, d)) * 2.0,
        "b1": rng.normal(size=hidden),
        "W2": rng.normal(size=hidden),
        "b2": np.float64(0.1),
        "x_min": np.array([90.0, 60.0, 0.0, 0.0][:d]),
        "x_max": np.array([100.0, 110.0, 20.0, 10.0][:d]),
        "y_gain": np.float64(1.0),
        "y_offset": np.float64(0.0),
        "threshold": np.float64(0.0),
    }
    return ANNController(arrays, list(features), name="ann")


def run_policy(env, policy, seed):
    obs, info = env.reset(seed=seed)
    policy.reset()
    actions, vc, il, applied = [], [info["vc_v"]], [info["il_a"]], []
    while True:
        a = policy(obs, info)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        vc.append(info["vc_v"])
        il.append(info["il_a"])
        applied.append(info["u_applied"])
        if term or trunc:
            return np.array(actions), np.array(vc), np.array(il), np.array(applied), (term, trunc)


# --- Optional, layered ----------------------------------------------------------------------------
def test_boostnet_and_the_pipeline_import_without_gymnasium():
    """With gymnasium and uppaal-gym hidden, the package, the stages' bodies and the controllers
    import, and boostnet.envs says what to install."""
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('gymnasium', 'uppaal_gym'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import boostnet, boostnet.controllers, boostnet.simulation, boostnet.pipeline.runner\n"
        "import boostnet.pipeline.simulate, boostnet.pipeline.evaluate\n"
        "assert not [m for m in sys.modules if m.startswith(('gymnasium', 'boostnet.envs'))]\n"
        "try:\n"
        "    import boostnet.envs\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "boostnet.envs needs gymnasium: pip install -e '.[peers]'" in r.stdout


def test_require_skips_without_the_variable_and_fails_with_it(monkeypatch):
    monkeypatch.delenv(REQUIRE_VAR, raising=False)
    with pytest.raises(pytest.skip.Exception, match="no_such_peer_module is not installed"):
        require("no_such_peer_module")
    monkeypatch.setenv(REQUIRE_VAR, "1")
    with pytest.raises(pytest.fail.Exception, match="BOOSTNET_REQUIRE_PEERS=1 requires it"):
        require("no_such_peer_module")


def test_envs_sit_above_the_core_and_nothing_imports_them():
    graph = import_graph(ROOT)
    env_mods = [m for m in graph if m == "boostnet.envs" or m.startswith("boostnet.envs.")]
    assert "boostnet.envs.boost_env" in env_mods and "boostnet.envs.adapter" in env_mods
    for m in env_mods:  # the core only (and each other)
        bad = [d for d in graph[m] if not d.startswith(CORE + ("boostnet.envs",)) and d != "boostnet"]
        assert bad == [], m
    users = [
        m
        for m, deps in graph.items()
        if m not in env_mods and any(d.startswith("boostnet.envs") for d in deps)
    ]
    assert users == []


# --- The environment -------------------------------------------------------------------------------
def test_registered_on_import_and_passes_the_env_checker(gym, envs):
    from gymnasium.utils.env_checker import check_env

    assert gym.spec("boostnet/BoostConverter-v0").entry_point == "boostnet.envs.boost_env:BoostConverterEnv"
    for kwargs in (
        {"plant": "paper", "scenario": "paper_normal"},
        {"plant": dict(PAPER, name="p"), "scenario": EVENTS, "observe_load": True, "reward": "uppaal"},
    ):
        env = gym.make("boostnet/BoostConverter-v0", **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the checker's warnings fail the test too
            check_env(env.unwrapped)
        obs, _ = env.reset(seed=0)
        assert obs.dtype == np.float32 and obs.shape == (4 if kwargs.get("observe_load") else 3,)
        assert env.action_space == gym.spaces.Discrete(2)


def test_observation_is_the_float32_measurement(gym, envs):
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario=EVENTS, observe_load=True)
    obs, info = env.reset(seed=1)
    for _ in range(3):
        obs, _, _, _, info = env.step(1)
    expect = [info["vref_v"], info["vc_meas_v"], info["il_meas_a"], info["vc_meas_v"] / info["load_ohm"]]
    np.testing.assert_array_equal(obs, np.array(expect, dtype=np.float32))
    assert info["vc_meas_v"] != info["vc_v"]  # noise: the measurement is not the state


def test_truncated_at_the_scenario_end_terminated_outside_the_safe_set(gym, envs):
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario="paper_normal", duration_s=0.001)
    env.reset(seed=0)
    flags = [env.step(0)[2:4] for _ in range(20)]
    assert flags == [(False, False)] * 19 + [(False, True)]  # 1 ms = 20 periods at 20 kHz
    env = gym.make(
        "boostnet/BoostConverter-v0", plant="paper", scenario="paper_normal", safe_set={"il_a": [0.0, 0.05]}
    )
    env.reset(seed=0)
    steps = 0
    while True:  # switch ON: the current climbs 7 A/ms, out of [0, 0.05] A at the first period
        steps += 1
        _, _, term, trunc, info = env.step(1)
        if term or trunc:
            break
    assert (steps, term, trunc, info["safe"]) == (1, True, False, False)


def test_rewards_by_name(gym, envs):
    state = dict(vref_v=15.0, vc_v=14.0, il_a=1.35, u=1, u_prev=0)
    assert envs.make_reward("squared_error")(*state.values()) == -1.0
    assert envs.make_reward("abs_error")(*state.values()) == -1.0
    assert envs.make_reward("uppaal")(*state.values()) == pytest.approx(-(1.0 + 1.0 / 3.0))
    assert envs.make_reward({"name": "squared_error_switching", "w_sw_v2": 0.5})(*state.values()) == -1.5
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario="paper_normal", reward="abs_error")
    env.reset(seed=0)
    _, r, _, _, info = env.step(0)
    assert r == -abs(info["vref_v"] - info["vc_v"])


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"reward": "nope"}, "reward='nope' is not allowed: expected one of ['abs_error', 'squared_error'"),
        ({"reward": {"name": "uppaal", "w": 1}}, "reward.w=1 is not allowed: expected one of the keys"),
        ({"reward": {"name": "uppaal", "il_ref_a": "x"}}, "reward.il_ref_a='x' is not allowed"),
        ({"scenario": "nope"}, "scenario='nope' is not allowed: expected one of ["),
        ({"scenario": {**EVENTS, "vref_v": [[0.0, 50.0]]}}, "boost converter cannot step down"),
        ({"plant": "nope"}, "plant='nope' is not allowed: expected one of ["),
        ({"plant": dict(PAPER, l_h=-1.0)}, "plant.l_h=-1.0 is not allowed"),
        ({"plant": dict(PAPER, r=1)}, "plant.r=1 is not allowed: expected one of the keys"),
        ({"safe_set": {"vc_v": [2, 1]}}, "safe_set.vc_v=[2, 1] is not allowed"),
        ({"observe_load": 1}, "observe_load=1 is not allowed"),
        # DC-microgrid loads and sources are the simulator's, not the environment's (issue 20)
        ({"scenario": "cpl_step"}, "scenario cpl_step: load_w='given' is not allowed"),
        ({"scenario": "pv_sag"}, "scenario pv_sag: source='given' is not allowed"),
    ],
)
def test_bad_config_is_one_line_naming_key_value_allowed(envs, kwargs, needle):
    args = {"plant": "paper", "scenario": "paper_normal", **kwargs}
    with pytest.raises(ConfigError) as err:
        envs.BoostConverterEnv(**args)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_a_true_series_resistance_beyond_1_kohm_is_refused_at_reset(envs):
    """The environment asks for the true plant as the simulator does (Scenario.true_plant)."""
    env = envs.BoostConverterEnv(plant="paper", scenario={**EVENTS, "plant": {"rl_scale": 1e300}})
    with pytest.raises(ConfigError) as err:
        env.reset(seed=0)
    assert "plant.rl_scale=1e+300 is not allowed" in str(err.value) and "\n" not in str(err.value)


def test_reset_seed_draws_the_random_load_as_the_simulate_stage(gym, envs):
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario="train")
    loads = {}
    for seed in (3, 3, 4):
        env.reset(seed=seed)
        loads.setdefault(seed, []).append(env.unwrapped.scenario.load_ohm)
    assert loads[3][0] == loads[3][1] and loads[3][0] != loads[4][0]
    stage = load_scenario("train", SCENARIO_DIR, ROOT, rng=np.random.default_rng(3), default_vin_v=70.0)
    assert stage.load_ohm == loads[3][0]


# --- The adapter ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "controller, scenario",
    [
        (MPC(), EVENTS),
        (MPC(horizon=3, load_feedforward=True), EVENTS),
        (random_ann(), EVENTS),
        (random_ann(("vref_v", "vc_v", "il_a", "io_a"), seed=2), EVENTS),
        (MPC(), {**EVENTS, "name": "env_delay", "delay_periods": 1}),
        # a relative true-plant mismatch (l_scale, c_scale) is the simulator's true plant too
        (MPC(), {**EVENTS, "name": "env_scaled", "plant": {"l_scale": 1.2, "c_scale": 0.8}}),
    ],
    ids=["mpc", "mpc_n3_ff", "ann", "ann_io", "mpc_delay", "mpc_scaled"],
)
def test_adapter_in_the_env_gives_the_simulators_trajectory(gym, envs, controller, scenario):
    """Independent check: the environment's own loop and the adapter against boostnet.simulation."""
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario=scenario)
    policy = envs.ControllerPolicy(controller, "paper", EXACT_MAP)
    actions, vc, il, applied, flags = run_policy(env, policy, seed=7)
    res = simulate([parse_scenario(scenario)], controller, dict(PAPER), seed=7)
    n = res.n_steps[0]
    assert flags == (False, True) and len(actions) == n == 1000
    assert 0.05 < actions.mean() < 0.95  # it switches (not a trivially constant run)
    np.testing.assert_array_equal(actions, res.decision[:n, 0])
    np.testing.assert_array_equal(applied, res.s[:n, 0])
    np.testing.assert_array_equal(vc, res.vc_v[:, 0])
    np.testing.assert_array_equal(il, res.il_a[:, 0])


def test_adapter_on_float32_observations_regulates_like_the_simulator(gym, envs):
    """The observation alone (float32, load from io_a): the same closed loop up to rounding."""
    sc = {**EVENTS, "noise": {}, "duration_s": 0.1, "load_ohm": [[0.0, 20.0], [0.05, 40.0]]}
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario=sc, observe_load=True)
    obs_map = {"vref_v": 0, "vc_v": 1, "il_a": 2, "g_s": lambda obs, info: obs[3] / obs[1], "vin_v": 70.0}
    actions, vc, *_ = run_policy(env, envs.ControllerPolicy(MPC(), "paper", obs_map), seed=0)
    res = simulate([parse_scenario(sc)], MPC(), dict(PAPER))
    first_diff = (
        int(np.argmax(actions != res.decision[:-1, 0])) if (actions != res.decision[:-1, 0]).any() else None
    )
    assert first_diff is None or first_diff > 100
    assert abs(vc[-500:].mean() - res.vc_v[-500:, 0].mean()) < 0.02


def test_pi_through_the_sigma_delta_modulator_regulates(gym, envs):
    import yaml

    from boostnet.controllers.pi import PICascade

    gains = yaml.safe_load((ROOT / "conf" / "controllers" / "default.yaml").read_text())["pi_tuned"]
    sc = {**EVENTS, "noise": {}, "duration_s": 0.1, "vref_v": [[0.0, 95.0]], "vin_v": [[0.0, 70.0]]}
    sc["load_ohm"] = [[0.0, 20.0]]
    env = gym.make("boostnet/BoostConverter-v0", plant="paper", scenario=sc)
    policy = envs.ControllerPolicy(PICascade(**gains), "paper", EXACT_MAP)
    actions, vc, *_ = run_policy(env, policy, seed=0)
    assert set(np.unique(actions)) == {0, 1}
    assert abs(vc[-400:].mean() - 95.0) < 0.5  # 95 V within 0.5 V over the last 20 ms


def test_sigma_delta_follows_the_duty(envs):
    sd = envs.SigmaDelta()
    duty = np.array([0.0, 0.3, 0.5, 0.97, 1.0])
    total = sum(sd(duty) for _ in range(1000))
    np.testing.assert_allclose(total / 1000, duty, atol=1e-3)


def test_adapter_is_batched(envs):
    """One decide for B observations, equal to B single ones."""
    obs = np.array([[95.0, 90.0, 5.0], [95.0, 96.0, 1.0], [100.0, 99.0, 8.0]])
    m = {"vref_v": 0, "vc_v": 1, "il_a": 2, "load_ohm": 20.0}
    batched = envs.ControllerPolicy(MPC(), "paper", m)(obs)
    single = [envs.ControllerPolicy(MPC(), "paper", m)(o) for o in obs]
    assert batched.tolist() == single and len(set(single)) == 2


@pytest.mark.parametrize(
    "obs_map, needle",
    [
        ({"vref_v": 0, "vc_v": 1, "load_ohm": 20.0}, "obs_map.il_a=None is not allowed"),
        ({"vref_v": 0, "vc_v": 1, "il_a": 2}, "obs_map.load_ohm=None is not allowed"),
        ({"vref_v": 0, "vc_v": 1, "il_a": 2, "load_ohm": 1.0, "x": 1}, "obs_map.x=1 is not allowed"),
        ({"vref_v": "obs0", "vc_v": 1, "il_a": 2, "load_ohm": 1.0}, "obs_map.vref_v='obs0' is not allowed"),
    ],
)
def test_bad_observation_maps_are_one_line(envs, obs_map, needle):
    with pytest.raises(ConfigError) as err:
        envs.ControllerPolicy(MPC(), "paper", obs_map)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_a_callable_observation_map_must_return_every_key(envs):
    policy = envs.ControllerPolicy(MPC(), "paper", lambda obs, info: {"vc_v": obs[1], "il_a": obs[2]})
    with pytest.raises(ConfigError, match=r"obs_map\(obs, info\)=\['il_a', 'vc_v'\] is not allowed"):
        policy(np.array([95.0, 90.0, 5.0]))


def test_the_env_scores_a_nan_reward_worst_not_best():
    pytest.importorskip("gymnasium")
    from boostnet.envs.boost_env import BoostConverterEnv

    env = BoostConverterEnv(reward=lambda *a: float("nan"), duration_s=0.001)
    env.reset(seed=0)
    _, r, *_ = env.step(1)
    assert r < -1e300


def test_the_env_refuses_step_after_the_episode_ended():
    pytest.importorskip("gymnasium")
    from boostnet.envs.boost_env import BoostConverterEnv

    env = BoostConverterEnv(duration_s=0.0002)
    env.reset(seed=0)
    truncated = False
    for _ in range(1000):
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            break
    assert truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    env.step(0)  # a new episode steps again


def test_the_env_refuses_a_divergence_bound_that_makes_infinite_observation_bounds():
    pytest.importorskip("gymnasium")
    from boostnet.envs.boost_env import BoostConverterEnv

    with pytest.raises(ConfigError, match="diverge_v"):
        BoostConverterEnv(diverge_v=1e308)
    import numpy as np

    assert np.all(np.isfinite(BoostConverterEnv(diverge_v=1e9).observation_space.high))
