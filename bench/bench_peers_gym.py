"""boostnet in uppaal-gym's ``DCDCBoostConverter-v0`` (issue #19 part 3), and how far the two models drift.

    python -m bench.bench_peers_gym            # 100 episodes x 10 000 steps per policy; writes bench/results/peers_gym.md
    python -m bench.bench_peers_gym --quick    # 3 episodes x 300 steps (smoke), prints the markdown

Needs the ``peers`` extra (gymnasium, uppaal-gym 1.0.1). Policies, each over the same seeded
episodes (seed s: ``reset(seed=s)`` and the load walk of ``np.random.seed(s)``, see
:func:`boostnet.envs.uppaal.seed_load_walk`), stepped through ``gym.make`` with the time limit raised
to the episode length:

* ``mpc``: conf/expert/mpc.yaml's MPC with :data:`EXPERT` (gain, bias and current limit for
  10 -> 15 V), through :class:`boostnet.envs.ControllerPolicy` and :data:`boostnet.envs.uppaal.OBS_MAP`
  (model: conf/plant/uppaal_gym.yaml; the load its model predicts with is the observed R, the load
  of the step just taken);
* ``ann_br``: the BR network that boostnet's pipeline trained on that plant (:data:`ANN_DIR`, made by
  the stages with :data:`PIPELINE_ARGS`), through the same adapter;
* ``random``: switch ON with probability 1/2 each step (``default_rng(seed)``);
* ``hysteresis``: :func:`hysteresis` (ON below vref - band, OFF above vref + band or at il >= i_high).

An episode runs its 10 000 steps whatever happens: the environment allows steps after
``terminated``, so beside the episode's length as the environment defines it (the first step that
leaves the safe set), the steps outside the safe set over all 10 000 are counted. The
environment's cost is its ``dist`` (sum over the steps of (vc - 15)^2 + |il - 0.35| / 3) at the
episode's end (the first exit, or step 10 000).

Drift: one action sequence (each policy's actions in the first episode) replayed open loop from
the environment's reset state, with the load sequence that episode had, on boostnet's exact plant
(:func:`boostnet.plant.step_switch`), on the environment's Euler model in float64
(:func:`boostnet.envs.uppaal.euler_step`) and as the environment stepped it (float32).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
ANN_DIR = ROOT / "data" / "uppaal" / "train" / "br"
RESULTS = ROOT / "bench" / "results" / "peers_gym.md"
#: The MPC of conf/expert/mpc.yaml with these changes for 10 -> 15 V (its gain of 10 A/V leaves the
#: safe set: its one-period current steps of ~1.1 A ON / ~0.55 A OFF overshoot the 1 V band). K from
#: a scan on seeds 0-9 at 2.5 A (1.5-5 A/V never left the set in 10 000 steps; 6 left it in 5 of 10
#: episodes, 8 in all 10; 10 A/V at 3 A in all 10), the middle of the safe range rather than its
#: cheapest (4 A/V); the bias is the
#: environment's il_ref; 2.5 A keeps a one-period ON step from the limit below the 4 A bound.
EXPERT = {"k_a_per_v": 3.0, "i_bias_a": 0.35, "i_max_a": 2.5}
#: Hysteresis baseline, from a 4 x 4 scan on seeds 0-5 (3000 steps): the lowest cost per step
#: among the settings that never left the safe set (i_high 1.0 A; 1.5 A and above all left it).
HYSTERESIS = {"band_v": 0.05, "i_high_a": 1.0}
#: The stages' arguments that made ANN_DIR (python -m stages.<stage> ARGS, for simulate, split,
#: search, train, evaluate and report).
PIPELINE_ARGS = (
    "plant=uppaal_gym simulate.scenario=uppaal_train paths.data_dir=data/uppaal paths.reports_dir=reports/uppaal "
    "expert.k_a_per_v=3.0 expert.i_bias_a=0.35 expert.i_max_a=2.5 scale=ci simulate.duration_s=null "
    "search.hidden=[2,3,4,6,8,12] search.seeds=2 search.epochs=100 models.br.epochs=300 "
    "models.mlp.max_iter=1000 train.restarts=2 evaluate.scenarios=[uppaal_steps] "
    "evaluate.controllers=[mpc,ann_br,ann_mlp] evaluate.literal_check=false"
)
SEED0 = 1000  # episode seeds SEED0 .. SEED0 + n - 1 (the tuning scans used 0-9)
DRIFT_AT = (1, 10, 100, 1000, 10_000)
#: What the issue said about the environment: checked against its source by :func:`facts`.
CLAIMED = {
    "Euler sub-steps per step": 10,
    "step (s)": 50e-6,
    "L (H)": 450e-6,
    "rL (ohm)": 0.3,
    "C (F)": 220e-6,
    "Vs (V)": 10.0,
    "Vref (V)": 15.0,
    "load range (ohm)": [30.0, 200.0],
    "load step per env step (ohm)": 30.0,
    "safe vc (V)": [14.5, 15.5],
    "safe il (A)": [0.0, 4.0],
}


# ---------------------------------------------------------------------------------------------
# Policies: obs (B, 3) = (il, vc, R) per episode -> actions (B,)
# ---------------------------------------------------------------------------------------------
def expert_config() -> dict:
    raw = yaml.safe_load((ROOT / "conf" / "expert" / "mpc.yaml").read_text())
    return {**raw, **EXPERT}


def mpc_policy():
    from boostnet.controllers import make_expert
    from boostnet.envs import ControllerPolicy, uppaal

    return ControllerPolicy(make_expert(expert_config()), "uppaal_gym", uppaal.OBS_MAP)


def ann_policy():
    from boostnet.controllers.ann import ANNController
    from boostnet.envs import ControllerPolicy, uppaal
    from boostnet.network import load_network

    arrays, meta = load_network(ANN_DIR)
    return ControllerPolicy(ANNController(arrays, meta["features"], "ann_br"), "uppaal_gym", uppaal.OBS_MAP)


class RandomPolicy:
    def __init__(self, seeds):
        self.rngs = [np.random.default_rng(s) for s in seeds]

    def __call__(self, obs):
        return np.array([int(r.integers(2)) for r in self.rngs])


def hysteresis(obs, u_prev, band_v, i_high_a, vref_v=15.0):
    """ON when vc < vref - band; OFF when vc > vref + band or il >= i_high; else the previous state."""
    il, vc = obs[:, 0], obs[:, 1]
    off = (il >= i_high_a) | (vc > vref_v + band_v)
    on = ~off & (vc < vref_v - band_v)
    return np.where(off, 0, np.where(on, 1, u_prev)).astype(np.int64)


class HysteresisPolicy:
    def __init__(self, seeds):
        self.u = np.zeros(len(seeds), dtype=np.int64)

    def __call__(self, obs):
        self.u = hysteresis(obs, self.u, **HYSTERESIS)
        return self.u


# ---------------------------------------------------------------------------------------------
# Episodes in lock-step
# ---------------------------------------------------------------------------------------------
def run_episodes(policy, seeds: list[int], n_steps: int) -> dict:
    """Every seed's episode of ``n_steps`` steps, side by side; ``policy(obs (B, 3)) -> (B,)``."""
    from boostnet.envs import uppaal

    envs = [uppaal.make(n_steps) for _ in seeds]
    obs = []
    for env, s in zip(envs, seeds):
        uppaal.seed_load_walk(env, s)
        obs.append(env.reset(seed=s)[0])
    b = len(seeds)
    first_exit = np.zeros(b, dtype=np.int64)  # 0: never left
    cost_at_exit = np.zeros(b)
    violations = np.zeros(b, dtype=np.int64)
    on_steps = np.zeros(b, dtype=np.int64)
    trace = {"action": [], "il_a": [], "vc_v": [], "load_ohm": []}  # episode 0, for the drift
    vc_min, vc_max = np.full(b, np.inf), np.full(b, -np.inf)
    t0 = time.perf_counter()
    for k in range(n_steps):
        a = np.asarray(policy(np.stack(obs)), dtype=np.int64)
        on_steps += a
        for j, env in enumerate(envs):
            o, _, term, trunc, _ = env.step(int(a[j]))
            obs[j] = o
            if term:
                violations[j] += 1
                if not first_exit[j]:
                    first_exit[j] = k + 1
                    cost_at_exit[j] = env.unwrapped.dist
        ob = np.stack(obs)
        vc_min, vc_max = np.minimum(vc_min, ob[:, 1]), np.maximum(vc_max, ob[:, 1])
        trace["action"].append(int(a[0]))
        trace["il_a"].append(float(ob[0, 0]))
        trace["vc_v"].append(float(ob[0, 1]))
        trace["load_ohm"].append(float(ob[0, 2]))
        if trunc and k + 1 < n_steps:  # pragma: no cover - the time limit is n_steps
            raise RuntimeError(f"truncated at step {k + 1} < {n_steps}")
    wall = time.perf_counter() - t0
    length = np.where(first_exit > 0, first_exit, n_steps)
    cost = np.where(first_exit > 0, cost_at_exit, [env.unwrapped.dist for env in envs])
    return {
        "episodes": b,
        "steps": n_steps,
        "left_safe_set": int((first_exit > 0).sum()),
        "violating_steps": int(violations.sum()),
        "violating_share": float(violations.sum() / (b * n_steps)),
        "length_mean": float(length.mean()),
        "length_median": float(np.median(length)),
        "length_min": int(length.min()),
        "cost_mean": float(cost.mean()),
        "cost_sd": float(cost.std(ddof=1)) if b > 1 else 0.0,
        "cost_per_step_mean": float((cost / length).mean()),
        "switch_on_share": float(on_steps.sum() / (b * n_steps)),
        "vc_min_v": float(vc_min.min()),
        "vc_max_v": float(vc_max.max()),
        "wall_s": wall,
        "trace": trace,
    }


# ---------------------------------------------------------------------------------------------
# Drift of the two models on one action and load sequence
# ---------------------------------------------------------------------------------------------
def drift(trace: dict, at=DRIFT_AT) -> dict:
    from boostnet.envs import uppaal
    from boostnet.plant import ModeMaps, PlantParams, step_switch

    plant = yaml.safe_load((ROOT / "conf" / "plant" / "uppaal_gym.yaml").read_text())
    t_s = 1.0 / plant["fs_hz"]
    p = PlantParams.broadcast(1, plant["l_h"], plant["c_f"], plant["rl_ohm"])
    vin = np.array([plant["vin_v"]])
    n = len(trace["action"])
    env_i, env_v = np.array(trace["il_a"]), np.array(trace["vc_v"])
    ex = np.zeros((n, 2))
    e64 = np.zeros((n, 2))
    e32 = np.zeros((n, 2))
    i, v = np.array([0.35]), np.array([15.0])  # the environment's reset state
    x64 = (0.35, 15.0)
    x32 = (np.float32(0.35), np.float32(15.0))
    for k, (a, r) in enumerate(zip(trace["action"], trace["load_ohm"])):
        g = np.array([1.0 / r])
        i, v = step_switch(i, v, np.array([float(a)]), vin, ModeMaps.build(p, g, t_s), p, g, t_s)
        ex[k] = i[0], v[0]
        x64 = uppaal.euler_step(*x64, r, a)
        e64[k] = x64
        x32 = tuple(np.float32(x) for x in uppaal.euler_step(*x32, np.float32(r), a, dtype=np.float32))
        e32[k] = x32
    env = np.column_stack([env_i, env_v])

    def gap(a, b):
        d = np.abs(a - b)
        marks = {str(m): {"di_a": float(d[m - 1, 0]), "dv_v": float(d[m - 1, 1])} for m in at if m <= n}
        return {"max_di_a": float(d[:, 0].max()), "max_dv_v": float(d[:, 1].max()), "at": marks}

    return {
        "steps": n,
        "exact_vs_env": gap(ex, env),
        "exact_vs_euler64": gap(ex, e64),
        "euler64_vs_env": gap(e64, env),
        "replica32_vs_env_max": float(
            np.abs(e32 - env).max()
        ),  # our float32 replica: 0 = it is the env's model
    }


# ---------------------------------------------------------------------------------------------
# Facts from the environment's own source
# ---------------------------------------------------------------------------------------------
def facts() -> dict:
    import inspect

    import gymnasium as gym
    import uppaal_gym
    from uppaal_gym.envs import dcdc_boost

    e = dcdc_boost.DCDCBoostConverterEnv()
    src = inspect.getsource(dcdc_boost)
    found = {
        "Euler sub-steps per step": int(round(1 / e.h)),
        "step (s)": 1.0 / e.scale,
        "L (H)": e.L,
        "rL (ohm)": e.RL,
        "C (F)": e.Co,
        "Vs (V)": e.vs,
        "Vref (V)": e.x2_ref,
        "load range (ohm)": [e.R_min, e.R_max],
        "load step per env step (ohm)": e.R_fluct,
        "safe vc (V)": [e.x2_min, e.x2_max],
        "safe il (A)": [e.x1_min, e.x1_max],
    }
    rows = [[k, CLAIMED[k], found[k], bool(np.allclose(CLAIMED[k], found[k]))] for k in CLAIMED]
    e.reset(seed=0)
    return {
        "version": getattr(uppaal_gym, "__version__", None) or _dist_version("uppaal-gym"),
        "gymnasium": gym.__version__,
        "rows": rows,
        "registered_max_episode_steps": gym.spec("DCDCBoostConverter-v0").max_episode_steps,
        "reset_state": [round(float(x), 6) for x in e._get_obs()],
        "il_ref_a": e.x1_ref,
        "load_walk_uses_global_numpy": "np.random.randint" in src and "self.np_random" not in src,
        "observation_space": [e.observation_space.low.tolist(), e.observation_space.high.tolist()],
    }


def _dist_version(name: str) -> str:
    from importlib.metadata import version

    return version(name)


# ---------------------------------------------------------------------------------------------
# Entry points
# ---------------------------------------------------------------------------------------------
def run(quick: bool) -> dict:
    n_ep, n_steps = (3, 300) if quick else (100, 10_000)
    seeds = list(range(SEED0, SEED0 + n_ep))
    from bench import load

    load_start = load()
    t0 = time.perf_counter()
    policies = {
        "mpc": mpc_policy,
        "ann_br": ann_policy,
        "random": RandomPolicy,
        "hysteresis": HysteresisPolicy,
    }
    results, notes, drifts = {}, {}, {}
    for name, make in policies.items():
        if name == "ann_br" and not (ANN_DIR / "weights.npz").is_file():
            notes[name] = (
                f"not run: no network at {ANN_DIR.relative_to(ROOT)} (run the pipeline with PIPELINE_ARGS)"
            )
            continue
        policy = make(seeds) if name in ("random", "hysteresis") else make()
        res = run_episodes(policy, seeds, n_steps)
        drifts[name] = drift(res.pop("trace"))
        results[name] = res
    out = {
        "quick": quick,
        "episodes": n_ep,
        "steps": n_steps,
        "seeds": [seeds[0], seeds[-1]],
        "expert": expert_config(),
        "hysteresis": HYSTERESIS,
        "policies": results,
        "notes": notes,
        "drift": drifts,
        "facts": facts(),
        "ann": _ann_meta(),
        "wall_s": time.perf_counter() - t0,
        "cpu_count": os.cpu_count(),
        "load_start": load_start,
        "load_end": load(),
    }
    return out


def _ann_meta() -> dict | None:
    """What made the network: its hidden size and test accuracy, and the expert it imitated."""
    if not (ANN_DIR / "model.json").is_file():
        return None
    meta = json.loads((ANN_DIR / "model.json").read_text())
    expert = (meta.get("config") or {}).get("expert") or {}
    metrics = ANN_DIR / "metrics.json"
    test = json.loads(metrics.read_text()).get("test_accuracy") if metrics.is_file() else None
    return {
        "hidden": meta.get("hidden"),
        "features": meta.get("features"),
        "test_accuracy": test,
        "same_expert": all(expert.get(k) == v for k, v in EXPERT.items()),
        "plant": ((meta.get("config") or {}).get("plant") or {}).get("name"),
    }


def _f(x, nd=3):
    return "-" if x is None else f"{x:.{nd}f}"


def markdown(result: dict) -> list[str]:
    r = result
    ex = r["expert"]
    lines = [
        "# boostnet in uppaal-gym's DCDCBoostConverter-v0",
        "",
        (
            f"{r['episodes']} seeded episodes (seeds {r['seeds'][0]}-{r['seeds'][1]}) of {r['steps']} steps "
            f"per policy, uppaal-gym {r['facts']['version']}, gymnasium {r['facts']['gymnasium']}; "
            f"wall time {r['wall_s']:.0f} s{' (quick)' if r['quick'] else ''} on {r['cpu_count']} CPUs "
            f"(one process; load average 1/5/15 min {r['load_start']} at start, {r['load_end']} at end)."
        ),
        "",
        "| policy | episodes leaving the safe set | violating steps (share) | episode length mean / median / min "
        "| env cost per episode (mean ± sd) | cost per step | switch ON | vc range (V) | wall (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, p in r["policies"].items():
        lines.append(
            f"| {name} | {p['left_safe_set']} / {p['episodes']} | {p['violating_steps']} ({100 * p['violating_share']:.2f} %) "
            f"| {p['length_mean']:.0f} / {p['length_median']:.0f} / {p['length_min']} "
            f"| {p['cost_mean']:.1f} ± {p['cost_sd']:.1f} | {p['cost_per_step_mean']:.4f} "
            f"| {100 * p['switch_on_share']:.1f} % | {p['vc_min_v']:.3f}-{p['vc_max_v']:.3f} | {p['wall_s']:.0f} |"
        )
    for name, note in r["notes"].items():
        lines.append(f"| {name} | {note} | | | | | | | |")
    lines += [
        "",
        "Episode length: steps until the environment's `terminated` (the first step outside 14.5-15.5 V, "
        "0-4 A), the full length if never. Violating steps: every step outside the safe set, the episode "
        "continued to its end after `terminated` (the environment allows it). Env cost: its `dist` "
        "(sum of (vc - 15)^2 + |il - 0.35| / 3) at the episode's end as it defines it (first exit or last step); "
        "cost per step: that over the episode's length. vc range: the observed voltages, all steps.",
        "",
        f"- mpc: conf/expert/mpc.yaml with K = {ex['k_a_per_v']} A/V, bias {ex['i_bias_a']} A, current limit "
        f"{ex['i_max_a']} A, horizon {ex['horizon']} (paper plant: 10 A/V, 6.5 A, 40 A), model conf/plant/uppaal_gym.yaml, "
        "its load the observed R.",
    ]
    ann = r.get("ann")
    if ann:
        acc = ann["test_accuracy"]
        lines.append(
            f"- ann_br: boostnet's pipeline on plant {ann['plant']} (hidden {ann['hidden']}, features {ann['features']}, "
            f"test accuracy {_f(100 * acc if acc is not None else None, 2)} %; trained on that MPC: {ann['same_expert']}), "
            f"`python -m stages.<stage> {PIPELINE_ARGS}`."
        )
    h = r["hysteresis"]
    lines += [
        f"- hysteresis: ON when vc < 15 - {h['band_v']} V; OFF when vc > 15 + {h['band_v']} V or il >= "
        f"{h['i_high_a']} A; otherwise the previous state (OFF at the start).",
        "- random: ON with probability 1/2 each step, `default_rng(seed)`.",
        "",
        "## Drift: boostnet's exact plant against the environment's Euler model",
        "",
        "Each policy's action sequence of its first episode, replayed open loop from the reset state "
        "(0.35 A, 15 V) with that episode's load sequence. |di| (A) / |dv| (V) after k steps; "
        "exact = boostnet.plant.step_switch, env = the environment's own float32 trajectory, "
        "euler64 = its Euler equations in float64. "
        "di = 0 where both models are in discontinuous conduction (il = 0) at that step.",
        "",
    ]
    marks = [m for m in DRIFT_AT if m <= r["steps"]]
    lines.append("| actions | pair | " + " | ".join(f"k = {m}" for m in marks) + " | max over all |")
    lines.append("| --- | --- | " + " | ".join("---" for _ in marks) + " | --- |")
    for name, d in r["drift"].items():
        for pair in ("exact_vs_env", "exact_vs_euler64", "euler64_vs_env"):
            g = d[pair]
            cells = [f"{g['at'][str(m)]['di_a']:.2e} / {g['at'][str(m)]['dv_v']:.2e}" for m in marks]
            lines.append(
                f"| {name} | {pair.replace('_vs_', ' vs ')} | "
                + " | ".join(cells)
                + f" | {g['max_di_a']:.2e} / {g['max_dv_v']:.2e} |"
            )
    worst = max(d["replica32_vs_env_max"] for d in r["drift"].values()) if r["drift"] else None
    lines += [
        "",
        f"The float32 replica of the environment's Euler step (boostnet.envs.uppaal.euler_step) reproduces its "
        f"trajectories to {worst:g} (largest difference over all sequences).",
        "",
        "## The environment, read from its source",
        "",
        "| fact | issue #19 says | source says | same |",
        "| --- | --- | --- | --- |",
    ]
    for k, claimed, found, same in r["facts"]["rows"]:
        lines.append(f"| {k} | {claimed} | {found} | {'yes' if same else '**no**'} |")
    f = r["facts"]
    lines += [
        "",
        f"- Registered with `max_episode_steps={f['registered_max_episode_steps']}`: `gym.make` truncates there; "
        "this benchmark passes `max_episode_steps` = the episode length.",
        f"- The load walk draws from numpy's global generator (`np.random.randint`): "
        f"{f['load_walk_uses_global_numpy']}; `reset(seed=...)` does not seed it. Each episode here gets "
        "`np.random.RandomState(seed)` (the draws of `np.random.seed(seed)`).",
        "- The load steps are integers in [-30, 30] ohm, redrawn until R stays in [30, 200]; R changes at the "
        "start of each step, so the observed R is the load of the step just taken.",
        f"- Reset is deterministic: (il, vc, R) = {f['reset_state']}; the cost also weighs |il - {f['il_ref_a']}| / 3.",
        "- The state is carried through the float32 observation each step (NumPy 2: float32 arithmetic); "
        "the OFF sub-step updates il first, clips it at 0, and uses the new il for vc; with il = 0 and the "
        "switch OFF the diode never conducts again, even for vc < Vs (boostnet's plant lets it).",
        f"- Observation space (il, vc, R) from {f['observation_space'][0]} to {f['observation_space'][1]}.",
    ]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="markdown file (default: bench/results/peers_gym.md, full only)",
    )
    args = ap.parse_args()
    from bench import git_commit

    result = run(args.quick)
    result["commit"] = git_commit()
    lines = markdown(result)
    lines[2] = lines[2] + f" Commit {result['commit']}."
    text = "\n".join(lines) + "\n"
    out = args.out or (None if args.quick else RESULTS)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    print(text)


def ensure_network() -> None:
    """Run the pipeline that makes :data:`ANN_DIR` (simulate, split, search, train; about 70 s on
    2 cores) where it is missing, so that ``make bench`` measures the network too."""
    import subprocess
    import sys

    if (ANN_DIR / "weights.npz").is_file():
        return
    for stage in ("simulate", "split", "search", "train"):
        subprocess.run(
            [sys.executable, "-m", f"stages.{stage}", *PIPELINE_ARGS.split()], cwd=ROOT, check=True
        )


def section(quick: bool) -> dict:
    """The ``peers_gym`` section of bench.run: one row per policy (the whole result, drift and the
    environment's facts included, under ``result``). Without the ``peers`` extra: no rows, a note."""
    from bench import load, table

    before = load()
    cols = [
        "policy",
        "episodes leaving the safe set",
        "violating steps",
        "mean episode length",
        "env cost per episode",
        "cost per step",
    ]
    title = "Peers: boostnet in uppaal-gym's DCDCBoostConverter-v0"
    try:
        import gymnasium  # noqa: F401
        import uppaal_gym  # noqa: F401
    except ImportError as exc:
        return table(
            "peers_gym",
            title,
            cols,
            [],
            f"not measured: {exc.name} is not installed (pip install -e '.[peers]').",
            summary={"available": False},
            load_before=before,
        )
    if not quick:
        ensure_network()
    r = run(quick)
    rows = [
        [
            name,
            f"{p['left_safe_set']} / {p['episodes']}",
            p["violating_steps"],
            int(p["length_mean"]) if float(p["length_mean"]).is_integer() else round(p["length_mean"], 1),
            f"{p['cost_mean']:.1f} ± {p['cost_sd']:.1f}",
            round(p["cost_per_step_mean"], 4),
        ]
        for name, p in r["policies"].items()
    ]
    drift = r["drift"].get("mpc", {}).get("exact_vs_env")
    note = (
        f"{r['episodes']} seeded episodes of {r['steps']} steps per policy (python -m bench.bench_peers_gym "
        "writes the full table, the drift and the environment's facts to bench/results/peers_gym.md). "
        + (" ".join(f"{k}: {v}." for k, v in r["notes"].items()) + " " if r["notes"] else "")
        + (
            f"Drift of boostnet's exact plant from the environment's Euler model on the MPC's actions: "
            f"max {drift['max_dv_v']:.3g} V / {drift['max_di_a']:.3g} A over the episode."
            if drift
            else ""
        )
    )
    return table(
        "peers_gym",
        title,
        cols,
        rows,
        note,
        summary={"available": True},
        load_before=before,
        extra={"result": r},
    )


if __name__ == "__main__":
    main()
