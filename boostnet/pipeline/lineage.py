"""Lineage: every stage's ``meta.json`` records the hashes of its inputs, outputs and config.

A stage reads an input only through :func:`verified_inputs`, which refuses a file that was
modified after its producer wrote it, or whose producer is stale (an upstream stage re-ran).
"""

from __future__ import annotations

from pathlib import Path

from boostnet import artifact_io
from boostnet.errors import MissingArtifactError

from .config import experiment_config
from .paths import data_dir


def lineage(cfg, inputs: list[Path], outputs: list[Path]) -> dict:
    """``meta.json`` fields tying a stage's outputs to its exact inputs and config."""
    root = data_dir(cfg)

    def rel(p: Path) -> str:
        return Path(p).resolve().relative_to(root.resolve()).as_posix()

    return {
        "config_sha256": artifact_io.config_hash(experiment_config(cfg)),
        "inputs": {rel(p): artifact_io.file_sha256(p) for p in inputs},
        "outputs": {rel(p): artifact_io.file_sha256(p) for p in outputs},
    }


def verified_inputs(cfg, producer: str, files: list[str]) -> list[Path]:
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
                root / producer, producer, f"stale ({f} changed after '{producer}' ran)"
            )
    return paths
