"""Shared glue of the stage entry points: project paths, config helpers, one-line errors."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from boostnet import artifact_io
from boostnet.errors import ConfigError, MissingArtifactError, SimulationError
from boostnet.plant import validate_params

ROOT = Path(__file__).resolve().parents[1]
CONF_DIR = ROOT / "conf"
SCENARIO_DIR = CONF_DIR / "scenario"


def project_path(p) -> Path:
    """Relative config paths resolve against the project root, never Hydra's run directory."""
    p = Path(str(p))
    return p if p.is_absolute() else ROOT / p


def data_dir(cfg: DictConfig) -> Path:
    return project_path(cfg.paths.data_dir)


def reports_dir(cfg: DictConfig) -> Path:
    return project_path(cfg.paths.reports_dir)


def to_dict(node) -> dict:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)


def experiment_config(cfg: DictConfig) -> dict:
    """The resolved config without ``paths``: where artifacts go is not what they contain."""
    d = to_dict(cfg)
    d.pop("paths", None)
    return d


def plant_model(cfg: DictConfig) -> dict:
    """The controllers' plant model from the ``plant`` group, validated."""
    p = to_dict(cfg.plant)
    validate_params(p["l_h"], p["c_f"], p["rl_ohm"], p["fs_hz"])
    vin = p["vin_v"]
    if isinstance(vin, bool) or not isinstance(vin, (int, float)) or not np.isfinite(vin) or vin <= 0:
        raise ConfigError("plant.vin_v", p["vin_v"], "a finite number > 0")
    return p


def check_seed(cfg: DictConfig) -> int:
    seed = cfg.seed
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigError("seed", seed, "an integer >= 0")
    return seed


def one_line_errors(fn):
    """Bad input ends with one line on stderr and exit status 2 (no traceback, nothing written)."""

    @functools.wraps(fn)
    def wrapper(cfg):
        try:
            from ._validate import validate_config  # late: it imports the stage modules

            validate_config(cfg)
            return fn(cfg)
        except (ConfigError, MissingArtifactError, SimulationError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)

    return wrapper


# --- Lineage: every stage's meta.json records the hashes of its inputs and outputs. -----------
def lineage(cfg: DictConfig, inputs: list[Path], outputs: list[Path]) -> dict:
    """``meta.json`` fields tying a stage's outputs to its exact inputs and config."""
    root = data_dir(cfg)

    def rel(p: Path) -> str:
        return Path(p).resolve().relative_to(root.resolve()).as_posix()

    return {
        "config_sha256": artifact_io.config_hash(experiment_config(cfg)),
        "inputs": {rel(p): artifact_io.file_sha256(p) for p in inputs},
        "outputs": {rel(p): artifact_io.file_sha256(p) for p in outputs},
    }


def verified_inputs(cfg: DictConfig, producer: str, files: list[str]) -> list[Path]:
    """Refuse inputs that are missing, modified since ``producer`` wrote them, or stale.

    Stale: ``producer`` itself was made from upstream files that have changed since (a stage
    upstream of it re-ran). Either way the message names the stage to re-run.
    """
    root = data_dir(cfg)
    meta_path = root / producer / "meta.json"
    paths = [root / f for f in files]
    for p in paths:
        if not p.is_file():
            raise MissingArtifactError(p, producer)
    if not meta_path.is_file():
        return paths  # nothing recorded (artifacts from elsewhere): nothing to contradict
    meta = artifact_io.read_json(meta_path, producer)
    recorded = meta.get("outputs", {})
    for f, p in zip(files, paths):
        if f in recorded and recorded[f] != artifact_io.file_sha256(p):
            raise MissingArtifactError(p, producer, f"modified since the '{producer}' stage wrote it")
    for f, sha in meta.get("inputs", {}).items():
        up = root / f
        # An upstream file that is gone cannot be checked (e.g. a copied stage folder); one
        # that is there but differs means the producer must re-run.
        if up.is_file() and artifact_io.file_sha256(up) != sha:
            raise MissingArtifactError(
                root / producer, producer, f"stale ({f} changed after '{producer}' ran)")
    return paths
