"""The Hydra callbacks the configs name (``hydra.callbacks``); each imports nothing heavy at load.

:class:`IsolatedJobs` (``conf/config.yaml``): a multirun whose jobs would share one data or
reports folder is refused before any job starts. :class:`SeedInputs` (``conf/paths/sweep.yaml``)
and :class:`MismatchScenarios` (``conf/sweep/mismatch.yaml``) prepare each job's inputs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

PER_JOB = (
    "${hydra:runtime.output_dir}",
    "${hydra:job.num}",
    "${hydra.job.num}",
    "${hydra:job.override_dirname}",
)


def shared_folders(config: DictConfig) -> list[str]:
    """The ``paths.*_dir`` keys of a multirun's config that every job would write into alike."""
    swept = {
        o.split("=", 1)[0].lstrip("+~")
        for o in (OmegaConf.select(config, "hydra.overrides.task") or [])
        if "," in o.split("=", 1)[-1] or "range(" in o or "choice(" in o
    }
    shared = []
    for key in ("data_dir", "reports_dir"):
        raw = OmegaConf.to_container(config.paths, resolve=False).get(key)
        if f"paths.{key}" in swept or "paths" in swept:
            continue
        if not any(p in str(raw) for p in PER_JOB):
            shared.append(f"paths.{key}={raw}")
    return shared


class IsolatedJobs(Callback):
    """Refuse a multirun whose jobs would write into the same folders (the last job would win)."""

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        if OmegaConf.select(config, "paths") is None:
            return
        shared = shared_folders(config)
        if shared:
            print(
                f"error: {shared[0]} is shared by every job of this multirun (the last job would win): "
                "expected paths=sweep (one folder per job) or a per-job paths.data_dir",
                file=sys.stderr,
            )
            sys.exit(2)


class SeedInputs(Callback):
    """Before each job: copy the upstream stage folders of ``paths.seed_from`` into its data folder.

    With ``paths=sweep`` every job has an empty data folder of its own; a sweep of one stage (say
    ``python -m stages.search -m paths=sweep paths.seed_from=data search.rule=one_se,best``) needs
    the folders upstream of it. ``paths.seed_from: null`` (the ``paths=sweep`` default) copies
    nothing: a whole-pipeline sweep makes every folder itself.
    """

    def on_job_start(self, config: DictConfig, **kwargs) -> None:
        from .paths import data_dir, project_path
        from .seeding import seed_inputs

        seed = OmegaConf.select(config, "paths.seed_from")
        if seed is None:
            return
        seed_inputs(str(config.hydra.job.name), project_path(seed), data_dir(config))


class MismatchScenarios(Callback):
    """Before each job: write the mismatched scenarios that ``evaluate.scenarios`` names.

    Every ``evaluate.scenarios`` entry inside the job's output folder is written from the shipped
    scenario of the same name, with the true L and C at ``mismatch.l_scale`` / ``mismatch.c_scale``
    times the shipped ones (boostnet.pipeline.seeding.write_mismatch_scenarios).
    """

    def on_job_start(self, config: DictConfig, **kwargs) -> None:
        from .config import to_dict
        from .paths import SCENARIO_DIR
        from .seeding import write_mismatch_scenarios

        out = Path(str(config.hydra.runtime.output_dir)).resolve()
        targets = [Path(str(s)) for s in config.evaluate.scenarios]
        targets = [t for t in targets if t.is_absolute() and out in t.resolve().parents]
        write_mismatch_scenarios(
            targets,
            SCENARIO_DIR,
            to_dict(config.plant),
            OmegaConf.select(config, "mismatch.l_scale", default=1.0),
            OmegaConf.select(config, "mismatch.c_scale", default=1.0),
        )
