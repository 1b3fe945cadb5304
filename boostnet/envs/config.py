"""The plant and scenario of an environment from the pipeline's own files, or from mappings.

``plant``: a name of ``conf/plant/<name>.yaml`` (``"paper"``), a path to such a YAML file, or a
mapping with ``vin_v, l_h, rl_ohm, c_f, fs_hz`` (and optionally ``name``). ``scenario``: a shipped
name (``conf/scenario/<name>.yaml``), a path, a mapping in the scenario schema of
:mod:`boostnet.scenario`, or a :class:`~boostnet.scenario.Scenario`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from ..errors import ConfigError, check_number
from ..plant import validate_params
from ..scenario import Scenario, load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[2]
PLANT_DIR = ROOT / "conf" / "plant"
SCENARIO_DIR = ROOT / "conf" / "scenario"
PLANT_KEYS = ("vin_v", "l_h", "rl_ohm", "c_f", "fs_hz")


def plant_names() -> list[str]:
    return sorted(p.stem for p in PLANT_DIR.glob("*.yaml"))


def load_plant(spec) -> dict:
    """The plant mapping of ``spec`` (see the module docstring), checked: one line on a bad one."""
    if isinstance(spec, (str, Path)):
        ref = str(spec)
        path = Path(ref) if ref.endswith((".yaml", ".yml")) or "/" in ref else PLANT_DIR / f"{ref}.yaml"
        if not path.is_file():
            raise ConfigError("plant", ref, f"one of {plant_names()} or a path to a YAML file")
        spec = yaml.safe_load(path.read_text())
    if not isinstance(spec, dict):
        raise ConfigError(
            "plant", spec, f"a plant name, a YAML path or a mapping with keys {list(PLANT_KEYS)}"
        )
    unknown = sorted(set(spec) - {*PLANT_KEYS, "name"}, key=str)
    if unknown:
        raise ConfigError(f"plant.{unknown[0]}", spec[unknown[0]], f"one of the keys {['name', *PLANT_KEYS]}")
    missing = [k for k in PLANT_KEYS if k not in spec]
    if missing:
        raise ConfigError(f"plant.{missing[0]}", None, "a number (required)")
    validate_params(spec["l_h"], spec["c_f"], spec["rl_ohm"], spec["fs_hz"])
    out = {k: float(spec[k]) for k in ("l_h", "c_f", "rl_ohm", "fs_hz")}
    out["vin_v"] = check_number("plant.vin_v", spec["vin_v"], lambda x: x > 0, "a finite number > 0")
    out["name"] = str(spec.get("name", "custom"))
    return out


def resolve_scenario(spec, rng: np.random.Generator, default_vin_v: float) -> Scenario:
    """The scenario of ``spec``; ``random_load`` is drawn from ``rng`` (the environment's).

    Resistor loads and ideal sources only: a scenario with a constant-current or constant-power
    load part or a ``source:`` is refused (the environment steps the resistor-only plant)."""
    if isinstance(spec, Scenario):
        sc = spec
    elif isinstance(spec, (str, Path)):
        sc = load_scenario(str(spec), SCENARIO_DIR, ROOT, rng=rng, default_vin_v=default_vin_v)
    elif isinstance(spec, dict):
        sc = parse_scenario(dict(spec), rng=rng, default_vin_v=default_vin_v)
    else:
        raise ConfigError("scenario", spec, "a shipped scenario name, a YAML path, a mapping or a Scenario")
    extra = [k for k in ("load_a", "load_w", "source") if getattr(sc, k) is not None]
    if extra:
        raise ConfigError(
            f"scenario {sc.name}: {extra[0]}",
            "given",
            "a resistor-only scenario here (the environment simulates load_ohm and an ideal vin_v; "
            "DC-microgrid loads and sources run in boostnet.simulation.simulate)",
        )
    return sc
