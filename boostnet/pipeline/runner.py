"""What every stage's Hydra entry calls: validate the whole config once, run the body, one-line errors.

``stages/<name>.py`` is only ``@hydra.main`` around :func:`main`. Before the body (declared in
:mod:`boostnet.pipeline.graph`) does any work, :func:`validate` checks the whole composed config:
the typed schema (:func:`boostnet.pipeline.settings.load`: unknown keys, types, ranges), then what
needs the core (scenario files, controller gains, the expert). Bad input of any kind ends with
one line on stderr and exit status 2, no traceback and nothing written.
"""

from __future__ import annotations

import importlib
import sys
from dataclasses import asdict

import numpy as np

from boostnet.errors import CheckFailed, ConfigError, MissingArtifactError, SimulationError, within

from . import settings as settings_schema
from .graph import STAGES
from .paths import ROOT, SCENARIO_DIR


def validate(cfg) -> settings_schema.Settings:
    """The whole config, checked; returns the typed settings."""
    from boostnet.controllers import make_expert
    from boostnet.scenario import load_scenario

    s = settings_schema.load(cfg)
    with within("expert"):
        make_expert(asdict(s.expert))
    from .registry import CONTROLLERS

    for name in ("pi_paper", "pi_tuned", "fixed_duty"):
        with within(f"controllers.{name}"):
            CONTROLLERS[name](s, None)  # the controllers check their own gains (ranges, shapes)
    # Every scenario a stage may load (each with its own generator: validating draws nothing the stage uses).
    refs = [s.simulate.scenario, *s.evaluate.scenarios, *s.export.closed_loop, *s.dagger.heldout]
    for ref in dict.fromkeys(refs):
        load_scenario(ref, SCENARIO_DIR, ROOT, rng=np.random.default_rng(s.seed), default_vin_v=s.plant.vin_v)
    return s


def body(stage: str):
    module, _, fn = STAGES[stage].body.partition(":")
    return getattr(importlib.import_module(module), fn)


def run(stage: str, cfg):
    """Validate, then run the stage's body (in-process; errors propagate)."""
    validate(cfg)
    return body(stage)(cfg)


def main(stage: str, cfg) -> None:
    """The Hydra entry's whole work: :func:`run` with bad input turned into one line and exit 2."""
    try:
        run(stage, cfg)
    except MissingArtifactError as exc:  # the library names the stage; how to run it is ours to say
        print(f"error: {exc} (make {exc.stage})", file=sys.stderr)
        sys.exit(2)
    except (ConfigError, SimulationError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except CheckFailed as exc:  # the stage wrote its evidence, but a check it ran did not pass
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)


def collect_main(cfg) -> None:
    """``stages.collect``: gather a sweep folder (boostnet.report.collect), one-line errors."""
    from omegaconf import OmegaConf

    try:
        args = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    except Exception:  # noqa: BLE001 - the one required key, sweep_dir, was not given
        print("error: sweep_dir is not given: expected sweep_dir=<the sweep folder>", file=sys.stderr)
        sys.exit(2)
    if (
        isinstance(args.get("dpi"), bool)
        or not isinstance(args.get("dpi"), int)
        or not 10 <= args["dpi"] <= 1000
    ):
        print(
            f"error: dpi={args.get('dpi')!r} is not allowed: expected an integer in 10..1000", file=sys.stderr
        )
        sys.exit(2)
    module, _, fn = "boostnet.report.collect:run".partition(":")
    try:
        getattr(importlib.import_module(module), fn)(args)
    except (ConfigError, MissingArtifactError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
