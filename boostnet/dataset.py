"""Generalising training data: many randomised episodes, simulated in one batched call.

The paper trained (and tested) at a single reference, 95 V; its network cannot follow a reference
step. This module draws a seeded set of training *episodes* that cover the operating range:

* reference ``vref_v`` uniform in [80, 120] V, ``vref_levels`` equal-length segments per episode
  (each level drawn anew, always at least ``min_boost_v`` above the input voltage);
* input voltage ``vin_v`` uniform in [60, 80] V (constant per episode);
* load power uniform in [0, 1500] W, ``load_levels`` equal-length segments per episode,
  R = Vref^2 / P with the reference at the segment's start (P = 0 is an open circuit);
* true L and C uniform within +-``lc_spread`` (20 %) of the nominal plant, per episode
  (the scenario's ``plant:`` key);
* initial state: a share ``startup_share`` of the episodes starts like the paper (v = Vin, i = 0),
  the others from a random state (v uniform in [Vin, 1.02 Vref], i uniform in [0, i0_max_a]) so
  that transients near every reference are seen without simulating every start-up.

Each episode is an ordinary :class:`boostnet.scenario.Scenario` (built by ``parse_scenario`` from the
scenario schema, so every draw is validated like a shipped scenario file), and all of them run in
lock-step in one :func:`boostnet.simulation.simulate` call.

Labels. The expert labels with full knowledge (:class:`TrueModelExpert`): it predicts with each
episode's *true* L and C, not with the nominal model. The network gets no L or C input, so either
way it learns one policy for the whole parameter range; labelling with the true plant makes the
targets the best decision at each state rather than a nominal controller's mistakes. For the
current-reference cost with N = 1 the two labellings differ only inside a band of about
T v / (2 L) ~ 0.1 A around the switching surface (C does not enter the N = 1 decision at all);
``label_disagreement`` measures that share on the data (``label_model: nominal`` labels with the
nominal model instead; the default is ``true_plant``).

No Hydra here: ``stages/simulate.py`` (dataset=general) and ``boostnet.learning.dagger`` call it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from .constraints import Integer, Options, Pair, Real, Text, validate_parameters
from .controllers.base import ControlContext, Controller
from .errors import ConfigError
from .plant import ModeMaps, PlantParams
from .scenario import Scenario, parse_scenario
from .simulation import RunResult, plant_batch, simulate

LABEL_MODELS = ("true_plant", "nominal")
_SHARE = Real(0, 1, allowed="a number in [0, 1]")
_ABOVE_0 = Real(0, None, "neither", allowed="a number > 0")

#: The general dataset's keys and what each may be (their values: conf/dataset/general.yaml).
SPEC = {
    "name": Text(),
    "episodes": Integer(1),
    "duration_s": _ABOVE_0,
    "stride": Integer(1),
    "vref_v": Pair(Real(0, None, "neither")),
    "vref_levels": Integer(1),
    "vin_v": Pair(Real(0, None, "neither")),
    "min_boost_v": _ABOVE_0,
    "load_w": Pair(Real(0, None, "left")),
    "load_levels": Integer(1),
    "lc_spread": Real(0, 1, "left", allowed="a number in [0, 1)"),
    "startup_share": _SHARE,
    "i0_max_a": Real(0, None, "left", allowed="a number >= 0"),
    "label_model": Options(LABEL_MODELS),
    "cpl_share": _SHARE,
    "pulsed_share": _SHARE,
}
KEYS = tuple(SPEC)
#: Microgrid episodes (issue 20): a pulse train of constant power, PULSE_S long every PULSE_EVERY_S
#: (the shipped pulsed_load's), and the cut-out of an episode's I/P load at this fraction of its Vin.
PULSE_S, PULSE_EVERY_S, CUTOUT_OF_VIN = 0.005, 0.05, 0.6


def load_features(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(io_a, iff_a) from a samples frame's vc_v, load_ohm and vin_v, as the closed-loop network
    measures them (boostnet.controllers.ann.FEATURES): v g and v^2 g / Vin, g = 1/R (0 when open)."""
    vc, load, vin = (df[c].to_numpy() for c in ("vc_v", "load_ohm", "vin_v"))
    with np.errstate(divide="ignore"):
        g = np.where(np.isinf(load), 0.0, 1.0 / load)
    return vc * g, vc * vc * g / vin


#: Columns of a general samples.parquet (docs/contract.md: the five first, then the extras).
#: ``io_a`` = v / R_load (load current), ``iff_a`` = v io / Vin (the input current a lossless converter
#: draws at that load: the general expert's feed-forward term), both from measured quantities.
COLUMNS = ("t_s", "vref_v", "vc_v", "il_a", "s_opt", "load_ohm", "vin_v", "io_a", "iff_a", "episode")


# ---------------------------------------------------------------------------------------------
# Spec validation
# ---------------------------------------------------------------------------------------------
def check_spec(raw: dict) -> dict:
    """The general dataset's settings, validated (unknown keys and bad values: one ConfigError)."""
    spec = dict(raw or {})
    unknown = sorted(set(spec) - set(KEYS))
    if unknown:
        raise ConfigError(unknown[0], spec[unknown[0]], f"one of the keys {sorted(KEYS)}")
    missing = [k for k in KEYS if spec.get(k) is None]
    if missing:
        raise ConfigError(missing[0], spec.get(missing[0]), "a value (conf/dataset/general.yaml has one)")
    out = validate_parameters(SPEC, spec)
    out.update({k: float(v) for k, v in out.items() if isinstance(SPEC[k], Real)})  # as the YAML's floats
    if out["cpl_share"] + out["pulsed_share"] > 1:
        raise ConfigError(
            "cpl_share+pulsed_share", out["cpl_share"] + out["pulsed_share"], "shares summing to at most 1"
        )
    if out["vref_v"][1] < out["vin_v"][0] + out["min_boost_v"]:
        raise ConfigError(
            "vref_v",
            out["vref_v"],
            f"a range reaching above vin_v low + min_boost_v ({out['vin_v'][0] + out['min_boost_v']} V)",
        )
    return out


# ---------------------------------------------------------------------------------------------
# Drawing episodes
# ---------------------------------------------------------------------------------------------
def draw_episode_dicts(
    spec: dict, model: dict, rng: np.random.Generator, prefix: str = "episode"
) -> list[dict]:
    """``spec['episodes']`` scenario mappings (the YAML schema), drawn from ``rng`` in a fixed order.

    Per episode the draws are: Vin, the Vref levels, the load powers, L and C factors, then the
    initial state (the order is part of the seeding contract: the same seed gives the same data);
    then, only where ``cpl_share`` or ``pulsed_share`` is > 0, the episode's kind and for a pulsed one
    its pulse power. A CPL episode draws its load powers as constant power (no resistor); a pulsed
    one adds constant-power pulses to its resistor steps. With both shares 0 the draws, and the
    data, are those of the resistor-only generator.
    """
    spec = check_spec(spec)
    dur = spec["duration_s"]
    out = []
    for e in range(spec["episodes"]):
        vin = float(rng.uniform(*spec["vin_v"]))
        lo = max(spec["vref_v"][0], vin + spec["min_boost_v"])
        hi = spec["vref_v"][1]
        vrefs = [float(rng.uniform(lo, hi)) for _ in range(spec["vref_levels"])]
        powers = rng.uniform(*spec["load_w"], size=spec["load_levels"])
        f_l, f_c = rng.uniform(1 - spec["lc_spread"], 1 + spec["lc_spread"], size=2)
        startup = bool(rng.uniform() < spec["startup_share"])
        u_v, u_i = rng.uniform(size=2)
        vr_t = [dur * j / spec["vref_levels"] for j in range(spec["vref_levels"])]
        ld_t = [dur * j / spec["load_levels"] for j in range(spec["load_levels"])]

        at_load = [
            vrefs[max(k for k, tk in enumerate(vr_t) if tk <= t)] for t in ld_t
        ]  # Vref at each load step
        ohms = [v**2 / p if p > 0 else math.inf for v, p in zip(at_load, powers)]
        vc0 = vin if startup else vin + u_v * (1.02 * vrefs[0] - vin)
        il0 = 0.0 if startup else u_i * spec["i0_max_a"]
        ep = {
            "name": f"{prefix}_{e:03d}",
            "duration_s": dur,
            "vref_v": [[t, v] for t, v in zip(vr_t, vrefs)],
            "load_ohm": [[t, r] for t, r in zip(ld_t, ohms)],
            "vin_v": [[0.0, vin]],
            "plant": {"l_h": float(model["l_h"] * f_l), "c_f": float(model["c_f"] * f_c)},
            "initial": {"vc_v": float(vc0), "il_a": float(il0)},
        }
        if spec["cpl_share"] or spec["pulsed_share"]:
            kind = float(rng.uniform())
            if kind < spec["cpl_share"]:
                ep["load_ohm"] = [[0.0, math.inf]]
                ep["load_w"] = [[t, float(p)] for t, p in zip(ld_t, powers)]
                ep["load_cutout_v"] = CUTOUT_OF_VIN * vin
            elif kind < spec["cpl_share"] + spec["pulsed_share"]:
                p = float(rng.uniform(*spec["load_w"]))
                starts = np.arange(PULSE_EVERY_S, dur - PULSE_S - 1e-9, PULSE_EVERY_S)
                ep["load_w"] = [[0.0, 0.0]] + [
                    x for t0 in starts for x in ([float(t0), p], [float(t0 + PULSE_S), 0.0])
                ]
                ep["load_cutout_v"] = CUTOUT_OF_VIN * vin
        out.append(ep)
    return out


def draw_episodes(
    spec: dict, model: dict, rng: np.random.Generator, prefix: str = "episode"
) -> list[Scenario]:
    """Validated :class:`Scenario` objects of :func:`draw_episode_dicts`."""
    return [
        parse_scenario(d, default_vin_v=model["vin_v"]) for d in draw_episode_dicts(spec, model, rng, prefix)
    ]


# ---------------------------------------------------------------------------------------------
# The labelling expert: the MPC predicting with each episode's true plant
# ---------------------------------------------------------------------------------------------
class TrueModelExpert(Controller):
    """Wraps an MPC so that it predicts with the true plant of each scenario (full knowledge).

    ``simulate`` hands every controller the nominal model's mode maps; this wrapper keeps its own
    maps built from ``true`` (one ``PlantParams`` row per scenario, e.g. from ``plant_batch``) and
    rebuilds the rows whose load changed. With ``true`` equal to the model it decides exactly like
    the wrapped MPC.
    """

    pwm = False

    def __init__(self, mpc: Controller, true: PlantParams, name: str = "mpc_true"):
        self.mpc, self.true, self.name = mpc, true, name
        self._g = None
        self._maps = None

    def reset(self, ctx: ControlContext) -> None:
        if self.true.batch != ctx.batch:
            raise ConfigError("TrueModelExpert", self.true.batch, f"one plant row per scenario ({ctx.batch})")
        self._g = np.array(ctx.g_s, dtype=np.float64)
        self._maps = ModeMaps.build(self.true, self._g, ctx.t_s)
        self.mpc.reset(self._ctx(ctx))

    def _ctx(self, ctx: ControlContext) -> ControlContext:
        return dataclasses.replace(ctx, model=self.true, maps=self._maps)

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        changed = ctx.g_s != self._g
        if changed.any():
            idx = np.flatnonzero(changed)
            self._g[idx] = ctx.g_s[idx]
            self._maps.update(idx, self.true, self._g, ctx.t_s)
        return self.mpc.decide(vc_v, il_a, vref_v, self._ctx(ctx))


def labelling_expert(
    mpc: Controller, scenarios: list[Scenario], model: dict, label_model: str = "true_plant"
) -> Controller:
    """The controller that labels ``scenarios``: the MPC with the true plants, or the MPC itself."""
    if label_model == "nominal":
        return mpc
    if label_model != "true_plant":
        raise ConfigError("label_model", label_model, f"one of {list(LABEL_MODELS)}")
    return TrueModelExpert(mpc, plant_batch(scenarios, model)[0])


# ---------------------------------------------------------------------------------------------
# Runs -> samples
# ---------------------------------------------------------------------------------------------
def samples_frame(
    res: RunResult, stride: int = 1, labels: str = "decision", episode_offset: int = 0
) -> pd.DataFrame:
    """Every ``stride``-th sample of every scenario of a batched run, episode-major.

    labels: ``decision`` (the acting controller's own decisions: expert rollouts) or ``shadow``
    (the shadow controller's: the expert's labels of the states a network visited, DAgger).
    Diverged samples (NaN) are dropped.
    """
    src = "decision" if labels == "decision" else "shadow_decision"
    if getattr(res, src) is None:
        raise ConfigError("labels", labels, "'decision', or 'shadow' for a run with a shadow controller")
    parts = []
    for b in range(len(res.scenarios)):
        df = res.trace(
            b, ("vref_v", "vc_meas_v", "il_meas_a", src, "load_ohm", "vin_v"), every=stride, ids=False
        )
        df = df.rename(columns={"vc_meas_v": "vc_v", "il_meas_a": "il_a", src: "s_opt"})
        df["io_a"], df["iff_a"] = load_features(df)
        df["episode"] = np.full(len(df), b + episode_offset, dtype=np.int64)
        parts.append(df[np.isfinite(df[["vc_v", "il_a", "s_opt"]]).all(axis=1)])
    out = pd.concat(parts, ignore_index=True)
    out["s_opt"] = out["s_opt"].astype(np.int64)
    return out[list(COLUMNS)]


def expert_rollouts(
    scenarios: list[Scenario],
    mpc: Controller,
    model: dict,
    *,
    stride: int = 1,
    label_model: str = "true_plant",
    seed: int = 0,
    episode_offset: int = 0,
    progress: bool = False,
) -> tuple[pd.DataFrame, RunResult]:
    """The labelling expert acting on every episode (one batched call): its samples and the run."""
    expert = labelling_expert(mpc, scenarios, model, label_model)
    res = simulate(scenarios, expert, model, seed=seed, progress=progress)
    return samples_frame(res, stride, "decision", episode_offset), res


def label_disagreement(scenarios: list[Scenario], mpc: Controller, model: dict, seed: int = 0) -> float:
    """Share of the states of a true-model expert rollout where the nominal-model MPC decides otherwise."""
    expert = TrueModelExpert(mpc, plant_batch(scenarios, model)[0])
    res = simulate(scenarios, expert, model, shadow=mpc, seed=seed)
    ok = np.isfinite(res.decision)
    return float(np.mean(~res.agree[ok]))


def episode_kind(sc: Scenario) -> str:
    """``cpl`` (constant-power load steps, no resistor), ``pulsed`` (constant-power pulses on
    resistor steps) or ``resistor``: the kinds :func:`draw_episode_dicts` draws."""
    if sc.load_w is None or not any(p > 0 for p in sc.load_w.value):
        return "resistor"
    return "cpl" if all(math.isinf(r) for r in sc.load_ohm.value) else "pulsed"


def episodes_table(scenarios: list[Scenario], model: dict) -> pd.DataFrame:
    """One row per episode: its draws (for meta.json, the report and the tests)."""
    rows = []
    for e, sc in enumerate(scenarios):
        finite = [r for r in sc.load_ohm.value if math.isfinite(r)]
        true = sc.true_plant(model)
        rows.append(
            {
                "episode": e,
                "name": sc.name,
                "vin_v": sc.vin_v.value[0],
                "vref_min_v": min(sc.vref_v.value),
                "vref_max_v": max(sc.vref_v.value),
                "load_min_ohm": min(finite) if finite else math.inf,
                "power_max_w": max(
                    (
                        v**2 / r
                        for v, r in zip([sc.vref_v.at(t) for t in sc.load_ohm.time_s], sc.load_ohm.value)
                    ),
                    default=0.0,
                ),
                "constant_power_max_w": max(sc.load_w.value) if sc.load_w is not None else 0.0,
                "l_h": true["l_h"],
                "c_f": true["c_f"],
                "vc0_v": sc.initial.get("vc_v"),
                "il0_a": sc.initial.get("il_a"),
            }
        )
    return pd.DataFrame(rows)


__all__ = [
    "COLUMNS",
    "KEYS",
    "LABEL_MODELS",
    "TrueModelExpert",
    "check_spec",
    "draw_episode_dicts",
    "draw_episodes",
    "episodes_table",
    "episode_kind",
    "expert_rollouts",
    "label_disagreement",
    "labelling_expert",
    "samples_frame",
]
