"""The Hydra callbacks the configs name (``hydra.callbacks``); each imports nothing heavy at load.

:class:`IsolatedJobs` (``conf/config.yaml``): a multirun whose jobs would share one data or
reports folder is refused before any job starts. :class:`SeedInputs` (``conf/paths/sweep.yaml``)
and :class:`MismatchScenarios` (``conf/sweep/mismatch.yaml``) prepare each job's inputs.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from boostnet.errors import ConfigError

PER_JOB = (
    "${hydra:runtime.output_dir}",
    "${hydra:job.num}",
    "${hydra.job.num}",
    "${hydra:job.override_dirname}",
)
NAME_MAX = 255  # bytes of one path component (Linux): a job folder is named after its overrides


def _task_overrides(config: DictConfig) -> list[str]:
    """The command line's overrides, as typed (never resolved: they may name Hydra's runtime)."""
    return list((OmegaConf.to_container(config.hydra.overrides, resolve=False) or {}).get("task") or [])


def _choices(value: str) -> list[str]:
    """The values of a sweep override's right-hand side (``a,b`` -> [a, b]; a list ``[a,b]`` is one)."""
    out, depth, quote, cur = [], 0, None, ""
    for ch in value:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[({":
            depth += 1
        elif ch in "])}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    return [*out, cur]


def _is_sweep(value: str) -> bool:
    return len(_choices(value)) > 1 or value.startswith(("range(", "choice(", "glob("))


def swept_keys(config: DictConfig) -> dict[str, str]:
    """key -> its swept values (as typed) of a multirun's command line."""
    out = {}
    for o in _task_overrides(config):
        key, _, value = o.partition("=")
        if _is_sweep(value):
            out[key.lstrip("+~")] = value
    return out


def shared_folders(config: DictConfig) -> list[str]:
    """The ``paths.*_dir`` entries that every job of a multirun would write into alike.

    A folder is per job when it is swept itself, comes from a swept ``paths`` group, or names a
    per-job value (Hydra's job folder, number or overrides, or a swept key). One job shares nothing.
    """
    swept = swept_keys(config)
    if not swept:
        return []
    raw_paths = OmegaConf.to_container(config.paths, resolve=False)
    shared = []
    for key in ("data_dir", "reports_dir"):
        raw = str(raw_paths.get(key))
        per_job = f"paths.{key}" in swept or "paths" in swept or any(p in raw for p in PER_JOB)
        per_job = per_job or any("${" + k + "}" in raw for k in swept)
        if not per_job:
            shared.append(f"paths.{key}={raw}")
    return shared


def longest_job_folder(config: DictConfig) -> int:
    """Bytes of the longest job folder name ``paths=sweep`` would make (Hydra's override_dirname)."""
    job = OmegaConf.to_container(config.hydra.job, resolve=False)
    exclude = set(((job.get("config") or {}).get("override_dirname") or {}).get("exclude_keys") or [])
    parts = []
    for o in _task_overrides(config):
        key, _, value = o.partition("=")
        if key.lstrip("+~") in exclude or key.startswith("hydra"):
            continue
        longest = max(_choices(value), key=len)
        parts.append(f"{key}={longest}")
    return len(",".join(sorted(parts)).encode())


class IsolatedJobs(Callback):
    """One folder per job in a multirun: the last job would otherwise overwrite the others.

    Before any job starts, a multirun whose data or reports folder is the same for every job is
    refused (and one whose job folder names would be too long). As each job starts, it claims its
    data and reports folders for its own overrides (a file under ``<sweep dir>/.claims/``, created
    exclusively): a second job with other overrides that resolves to a folder already claimed in
    this sweep (``paths=sweep,default``, a swept ``paths.seed_from``, repeated values, a fixed
    ``hydra.sweep.subdir``) is refused before it writes anything.
    """

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        if "paths" not in config:
            return
        try:
            self._check(config)
        except Exception as exc:  # noqa: BLE001 - a check that cannot decide must not let the jobs run
            _refuse(
                f"the multirun's folders could not be checked ({type(exc).__name__}: {exc}): expected paths=sweep"
            )

    @staticmethod
    def _check(config: DictConfig) -> None:
        shared = shared_folders(config)
        if shared:
            key = shared[0].split("=", 1)[0]
            _refuse(
                f"{shared[0]} is shared by every job of this multirun (the last job would win): expected "
                f"paths=sweep (one folder per job) or a per-job {key}"
            )
        n = longest_job_folder(config)
        subdir = str(OmegaConf.to_container(config.hydra.sweep, resolve=False).get("subdir"))
        if "override_dirname" in subdir and n > NAME_MAX:
            _refuse(
                f"hydra.sweep.subdir=<the job's overrides: {n} bytes> is not allowed: expected a job folder "
                f"name of at most {NAME_MAX} bytes (sweep fewer or shorter values)"
            )

    def on_job_start(self, config: DictConfig, **kwargs) -> None:
        claim_folders(config)


def claim_folders(config: DictConfig) -> None:
    """This job's data and reports folders, claimed for its overrides (see :class:`IsolatedJobs`)."""
    import hashlib

    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if HydraConfig.get().mode != RunMode.MULTIRUN or OmegaConf.select(config, "paths") is None:
        return
    job = HydraConfig.get()  # a job is its number and overrides (a stage after stage keeps both)
    me = f"job {job.job.num}\n" + "\n".join(sorted(job.overrides.task)) + "\n"
    claims = Path(str(config.hydra.sweep.dir)).resolve() / ".claims"
    claims.mkdir(parents=True, exist_ok=True)
    for key in ("data_dir", "reports_dir"):
        folder = Path(str(OmegaConf.select(config, f"paths.{key}"))).resolve()
        claim = claims / hashlib.sha256(str(folder).encode()).hexdigest()
        tmp = claims / f".{claim.name}.{os.getpid()}"
        tmp.write_text(me)
        try:
            os.link(tmp, claim)  # atomic, and with its content: fails if another job claimed it first
        except FileExistsError:
            if claim.read_text() != me:
                _refuse(
                    f"paths.{key}={folder} is also the folder of another job of this multirun: expected "
                    "one folder per job (paths=sweep, and no paths group, seed_from or value swept "
                    "into the same folder twice)"
                )
        finally:
            tmp.unlink()


def _refuse(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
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
        claim_folders(config)  # before anything is linked in: the folder must be this job's alone
        try:
            seed_inputs(str(config.hydra.job.name), project_path(seed), data_dir(config))
        except ConfigError as exc:  # Hydra would turn an exception in a callback into a warning
            _refuse(str(exc))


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
        from .settings import one_or_list

        targets = [Path(str(s)) for s in one_or_list(config.evaluate.scenarios)]
        targets = [t for t in targets if t.is_absolute() and out in t.resolve().parents]
        try:
            written = write_mismatch_scenarios(
                targets,
                SCENARIO_DIR,
                to_dict(config.plant),
                OmegaConf.select(config, "mismatch.l_scale", default=1.0),
                OmegaConf.select(config, "mismatch.c_scale", default=1.0),
            )
        except ConfigError as exc:  # Hydra would turn an exception in a callback into a warning
            _refuse(str(exc))
        for path in written:
            mark_variant(path)


def mark_variant(path: Path) -> None:
    """Declare a written mismatch scenario a variant of the shipped one it keeps the name of.

    The sweep compares like with like by name; the loader accepts a shipped name on another
    file only with ``variant_of`` (and then only a changed plant and description), and
    records it, so its results can never pass for the shipped scenario's."""
    import yaml

    raw = yaml.safe_load(path.read_text())
    raw["variant_of"] = raw["name"]
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(yaml.safe_dump(raw, sort_keys=False))
    os.replace(tmp, path)
