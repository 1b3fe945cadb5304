"""Preparing a sweep job's inputs: the upstream stage folders it reads, mismatched scenarios.

With ``paths=sweep`` every Hydra job has an empty data folder of its own; a sweep of one stage
needs the folders upstream of it (``paths.seed_from``), which :func:`seed_inputs` links in. The
stage graph (:mod:`boostnet.pipeline.graph`) says which those are.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import yaml

from boostnet.errors import ConfigError
from boostnet.scenario import true_plant

from .graph import STAGES, upstream

# What each stage reads (transitively): the folders a single-stage sweep job needs before it runs.
# dataset=general: evaluate's ann_br and the report's general section read dagger/ (an optional
# input: skipped where the source has none, as in the default pipeline).
UPSTREAM = {name: upstream(name) for name in STAGES}
SEEDED_FILE = ".seeded.json"


def _link_tree(src: Path, dst: Path) -> None:
    """Copy ``src`` to ``dst`` as hard links (a copy across file systems).

    Safe because every artifact write is atomic (a new file replaces the link): a job never writes
    through a link into the folder it was seeded from.
    """

    def link(s, d):
        try:
            os.link(s, d)
        except OSError:
            shutil.copy2(s, d)

    shutil.copytree(src, dst, copy_function=link)


def seed_inputs(stage: str, source: Path, dest: Path) -> list[str]:
    """Give a job's empty data folder the upstream stage folders its ``stage`` reads.

    Each folder of ``UPSTREAM[stage]`` that ``dest`` lacks and ``source`` has is copied (hard
    links); the copied ones are listed in ``dest/.seeded.json`` (so :func:`collect` skips them).
    Folders ``dest`` already has (a stage of this job ran earlier) are kept. Returns the copied
    names. A stage not in the pipeline (an unknown job name) gets nothing.
    """
    source, dest = Path(source).resolve(), Path(dest).resolve()
    if source == dest:
        return []
    if not source.is_dir():
        raise ConfigError("paths.seed_from", str(source), "an existing data folder (run the pipeline first)")
    copied = []
    for up in UPSTREAM.get(stage, ()):
        if (dest / up).exists() or not (source / up).is_dir():
            continue
        dest.mkdir(parents=True, exist_ok=True)
        _link_tree(source / up, dest / up)
        copied.append(up)
    if copied:
        record = dest / SEEDED_FILE
        old = json.loads(record.read_text()) if record.is_file() else {"stages": []}
        old["stages"] = sorted(set(old["stages"]) | set(copied))
        old["source"] = str(source)
        record.write_text(json.dumps(old, indent=2, sort_keys=True) + "\n")
    return copied


def write_mismatch_scenarios(
    targets: list[Path], scenario_dir: Path, model: dict, l_scale: float, c_scale: float
) -> list[Path]:
    """Write each ``targets[i]`` as the shipped scenario of the same stem, true L and C scaled.

    The true plant of the written scenario is the shipped one's (its ``plant:`` entries, absolute
    or relative, on the controllers' model ``model``) with ``l_h`` times ``l_scale`` and ``c_f`` times ``c_scale``. The
    name stays the shipped one, so the jobs of a sweep compare like with like.
    """
    for key, v in (("mismatch.l_scale", l_scale), ("mismatch.c_scale", c_scale)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ConfigError(key, v, "a finite number > 0")
    written = []
    for target in targets:
        target = Path(target)
        base = Path(scenario_dir) / f"{target.stem}.yaml"
        if not base.is_file():
            raise ConfigError(
                "evaluate.scenarios",
                str(target),
                f"a file named after a shipped scenario (no {base.name} in {scenario_dir})",
            )
        raw = yaml.safe_load(base.read_text())
        plant = dict(raw.get("plant") or {})
        true = true_plant(plant, model)  # the shipped scenario's own (absolute or relative) entries
        for scale in ("l_scale", "c_scale"):
            plant.pop(scale, None)
        plant["l_h"] = true["l_h"] * float(l_scale)
        plant["c_f"] = true["c_f"] * float(c_scale)
        raw["plant"] = plant
        raw["description"] = (
            f"{raw.get('description', raw.get('name', ''))} - true L x {l_scale:g}, "
            f"C x {c_scale:g} of {base.name}"
        )
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(yaml.safe_dump(raw, sort_keys=False))
        written.append(target)
    return written
