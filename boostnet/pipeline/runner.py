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


COLLECT_KEYS = ("sweep_dir", "out", "dpi")


def _collect_args(cfg) -> dict:
    """``stages.collect``'s arguments (conf/collect.yaml), checked: one ConfigError line otherwise."""
    from omegaconf import OmegaConf

    args = OmegaConf.to_container(cfg, resolve=False)
    unknown = sorted(set(args) - set(COLLECT_KEYS))
    if unknown:
        raise ConfigError(unknown[0], args[unknown[0]], f"one of the keys {list(COLLECT_KEYS)}")
    if not isinstance(args["sweep_dir"], str) or not args["sweep_dir"].strip() or args["sweep_dir"] == "???":
        raise ConfigError("sweep_dir", args["sweep_dir"], "the sweep folder (sweep_dir=<hydra.sweep.dir>)")
    if args["out"] is not None and (not isinstance(args["out"], str) or not args["out"].strip()):
        raise ConfigError("out", args["out"], "null (<sweep_dir>/collect) or a folder")
    dpi = args["dpi"]
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 10 <= dpi <= 1000:
        raise ConfigError("dpi", dpi, "an integer in 10..1000")
    return args


def collect_main(cfg) -> None:
    """``stages.collect``: gather a sweep folder (boostnet.report.collect), one-line errors."""
    module, _, fn = "boostnet.report.collect:run".partition(":")
    try:
        getattr(importlib.import_module(module), fn)(_collect_args(cfg))
    except (ConfigError, MissingArtifactError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:  # an output path that is a file, a read-only folder, a full disk
        print(
            f"error: {exc.filename or ''}: {exc.strerror or exc}: expected a writable folder (out=...)",
            file=sys.stderr,
        )
        sys.exit(2)
