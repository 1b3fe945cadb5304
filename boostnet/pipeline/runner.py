"""What every stage's Hydra entry calls: validate the whole config once, run the body, one-line errors.

``stages/<name>.py`` is only ``@hydra.main`` around :func:`main`. Before the body (declared in
:mod:`boostnet.pipeline.graph`) does any work, :func:`validate` checks the whole composed config:
the typed schema (:func:`boostnet.pipeline.settings.load`: unknown keys, types, ranges), then what
needs the core (scenario files, controller gains, the expert). Bad input of any kind ends with
one line on stderr and exit status 2, no traceback and nothing written.
"""

from __future__ import annotations

import errno
import importlib
import os
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from boostnet.errors import CheckFailed, ConfigError, MissingArtifactError, SimulationError, within

from . import settings as settings_schema
from .entry import job_started
from .graph import STAGES
from .lineage import check_stage_folder, destination
from .paths import ROOT, SCENARIO_DIR, project_path


def validate(cfg, stage: str | None = None) -> settings_schema.Settings:
    """The whole config, checked; returns the typed settings.

    With ``stage``, also the folder that stage writes: it must be (or be creatable as) a
    writable folder inside its ``paths.*_dir``."""
    from boostnet.controllers import make_expert
    from boostnet.scenario import load_scenario

    s = settings_schema.load(cfg)
    with within("expert"):
        make_expert(asdict(s.expert))
    from .registry import CONTROLLERS, user_controller

    for name in ("pi_paper", "pi_tuned", "fixed_duty"):
        with within(f"controllers.{name}"):
            CONTROLLERS[name](s, None)  # the controllers check their own gains (ranges, shapes)
    for name, entry in s.controllers.user.items():
        user_controller(name, entry)  # your own: imported and constructed with its parameters
    # Every scenario a stage may load (each with its own generator: validating draws nothing the stage uses).
    keyed: dict[str, str] = {}  # each reference and the first key that names it
    for key in ("simulate.scenario", "evaluate.scenarios", "export.closed_loop", "dagger.heldout"):
        for ref in [_select(s, key)] if key == "simulate.scenario" else _select(s, key):
            keyed.setdefault(ref, key)
    loaded = {}
    for ref, key in keyed.items():
        try:
            loaded[ref] = load_scenario(
                ref, SCENARIO_DIR, ROOT, rng=np.random.default_rng(s.seed), default_vin_v=s.plant.vin_v
            )
        except ConfigError as exc:
            if exc.key == "scenario" and exc.value == ref:  # an unknown name, a missing file: by its key
                raise ConfigError(key, ref, exc.allowed) from None
            raise
    for key in ("evaluate.scenarios", "export.closed_loop", "dagger.heldout"):
        _distinct_names(key, [(ref, loaded[ref].name) for ref in _select(s, key)])
    check_sizes(s, loaded)
    data, reports = _folders(s)
    if stage is not None:
        kind = STAGES[stage].target.partition(":")[0]
        sub = STAGES[stage].target.partition(":")[2].split("/")[0] if kind == "data" else ""
        _writable(f"paths.{kind}_dir", data if kind == "data" else reports, sub)
    return s


def _select(s, key: str):
    section, _, name = key.partition(".")
    return getattr(getattr(s, section), name)


def _distinct_names(key: str, refs_names: list) -> None:
    """Two references to one scenario (a name and its path, two files of one name) would give
    rows that cannot be told apart."""
    seen = {}
    for ref, name in refs_names:
        if name in seen:
            raise ConfigError(
                key, [seen[name], ref], f"scenarios with distinct names (both are named '{name}')"
            )
        seen[name] = ref


def memory_bytes() -> int:
    """This machine's physical memory (what the size checks compare against)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # not POSIX: assume a small machine
        return 4 * 2**30


def fits(key: str, periods: float) -> None:
    """``periods`` simulated periods in all fit within half this machine's memory (one line otherwise)."""
    from boostnet.scenario import BYTES_PER_PERIOD

    budget = memory_bytes() // 2
    if periods * BYTES_PER_PERIOD > budget:
        raise ConfigError(
            key,
            float(f"{periods:.6g}"),
            f"at most {budget // BYTES_PER_PERIOD} periods in all ({BYTES_PER_PERIOD} B each within half "
            f"this machine's {memory_bytes() / 2**30:.1f} GiB of memory)",
        )


def check_sizes(s: settings_schema.Settings, loaded: dict) -> None:
    """What the simulations will allocate, refused before they start: each run within
    :data:`~boostnet.scenario.MAX_PERIODS` with its events a period apart, each stage's total
    within half this machine's memory at :data:`~boostnet.scenario.BYTES_PER_PERIOD` a period."""
    from boostnet.scenario import MAX_EVENTS, MAX_PERIODS, seconds_hint

    fs = s.plant.fs_hz

    for ref, sc in loaded.items():
        sc.check_timing(fs, f"scenario {ref}")
    if s.simulate.duration_s is not None:  # simulate runs the first duration_s seconds only
        sim = loaded[s.simulate.scenario].truncated(s.simulate.duration_s)
        sim.check_timing(fs, f"scenario {s.simulate.scenario} (simulate.duration_s)")
    if s.dataset["name"] != "general":
        sim = loaded[s.simulate.scenario]
        duration = s.simulate.duration_s or sim.duration_s
        fits("simulate.duration_s x plant.fs_hz", duration * fs)
    total = sum(loaded[ref].periods(fs) for ref in s.evaluate.scenarios)
    fits("evaluate.controllers x evaluate.scenarios x plant.fs_hz", len(s.evaluate.controllers) * total)
    if s.dataset["name"] == "general":
        duration = s.simulate.duration_s or s.dataset.get("duration_s")
        if isinstance(duration, (int, float)) and not isinstance(duration, bool) and duration > 0:
            one = duration * fs
            if one > MAX_PERIODS:
                raise ConfigError(
                    "dataset.duration_s*plant.fs_hz",
                    float(f"{one:.6g}"),
                    f"at most {MAX_PERIODS} switching periods per episode (MAX_PERIODS)"
                    + seconds_hint(duration, lambda d: d * fs <= MAX_PERIODS, one),
                )
            for key in ("vref_levels", "load_levels"):  # one step each: events at least a period apart
                levels = s.dataset.get(key)
                if isinstance(levels, int) and levels > min(MAX_EVENTS, one):
                    raise ConfigError(
                        f"dataset.{key}",
                        levels,
                        f"an integer in 1..{int(min(MAX_EVENTS, one))} (at most MAX_EVENTS steps, each at "
                        "least one switching period long)",
                    )
            episodes = s.dataset.get("episodes")
            if isinstance(episodes, int) and not isinstance(episodes, bool):
                fits("dataset.episodes x dataset.duration_s x plant.fs_hz", episodes * one)
                fits("dagger.episodes x dataset.duration_s x plant.fs_hz", s.dagger.episodes * one)


def _folders(s: settings_schema.Settings) -> tuple[Path, Path]:
    """The data and reports folders, resolved: neither a file, nor a symlink loop, nor one inside
    the other (a stage would overwrite the report's files, or the report a stage's)."""
    out = []
    for key in ("data_dir", "reports_dir"):
        raw = getattr(s.paths, key)
        try:
            p = project_path(raw).resolve()
        except (OSError, RuntimeError):  # RuntimeError: a symlink loop (Python < 3.13)
            raise ConfigError(f"paths.{key}", raw, "a folder path without a symlink loop") from None
        if p.exists() and not p.is_dir():
            raise ConfigError(f"paths.{key}", raw, "a folder (this is a file)")
        out.append(p)
    data, reports = out
    if data == reports or data in reports.parents or reports in data.parents:
        raise ConfigError(
            "paths.reports_dir",
            s.paths.reports_dir,
            f"a folder apart from paths.data_dir={s.paths.data_dir} (neither inside the other): "
            "the stages and the report would overwrite each other's files",
        )
    return data, reports


def _writable(key: str, folder: Path, sub: str) -> None:
    """``folder`` (and the stage's ``sub`` folder in it) can be written: created if missing, and
    inside ``folder`` (a stage folder that is a symlink elsewhere would write outside it)."""
    target = folder / sub if sub else folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (OSError, RuntimeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        raise ConfigError(key, str(target), f"a folder that can be created and written ({why})") from None
    if sub:
        check_stage_folder(key, folder, sub)  # the check the stage's commit relies on, made early
    if not os.access(target if target.exists() else folder, os.W_OK | os.X_OK):
        raise ConfigError(key, str(target), "a writable folder (this one is read-only)")


def body(stage: str):
    module, _, fn = STAGES[stage].body.partition(":")
    return getattr(importlib.import_module(module), fn)


def run(stage: str, cfg):
    """Validate, then run the stage's body (in-process; errors propagate)."""
    validate(cfg, stage)
    return body(stage)(cfg)


class StageRefused(RuntimeError):
    """A refusal inside a submitit job (``hydra/launcher=slurm`` or ``submitit_local``): raised
    instead of exiting, so that the job records a failure the submitting side sees. A SystemExit
    leaves no result behind, and without SLURM accounting the job then looks unfinished forever."""


def _exit(code: int, line: str) -> None:
    print(line, file=sys.stderr)
    if os.environ.get("SUBMITIT_EXECUTOR"):
        raise StageRefused(f"{line} (exit status {code})")
    sys.exit(code)


def main(stage: str, cfg) -> None:
    """The Hydra entry's whole work: :func:`run` with bad input turned into one line and exit 2."""
    job_started()
    try:
        run(stage, cfg)
    except MissingArtifactError as exc:  # the library names the stage; how to run it is ours to say
        seed = cfg.paths.get("seed_from") if "paths" in cfg else None
        how = f"make {exc.stage}"
        if seed is not None and not (project_path(seed) / exc.stage).is_dir():  # the source lacks it too
            how += f", or a paths.seed_from with a {exc.stage}/ folder (paths.seed_from={seed} has none)"
        _exit(2, f"error: {exc} ({how})")
    except (ConfigError, SimulationError) as exc:
        _exit(2, f"error: {exc}")
    except CheckFailed as exc:  # the stage wrote its evidence, but a check it ran did not pass
        _exit(1, f"error: {exc}")
    except OSError as exc:  # the machine refused a write or read: full disk, read-only, permissions, loops
        _exit(2, f"error: {os_error_line(exc)}")


def os_error_line(exc: OSError) -> str:
    """One line for an OSError: the path, the system's reason (and its errno name), what to do."""
    code = errno.errorcode.get(exc.errno, "") if exc.errno else ""
    why = exc.strerror or str(exc) or type(exc).__name__
    where = exc.filename if exc.filename is not None else "<unknown path>"
    where = destination(where)  # a stage writes into a staging folder until its commit
    line = f"{where}: {why}" + (f" [{code}]" if code else "")
    line += ": expected a readable input and a writable folder with free space (paths.data_dir, paths.reports_dir)"
    return line.replace("\r", "\\r").replace("\n", "\\n")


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
    check_sweep_records(Path(args["sweep_dir"]))
    return args


def check_sweep_records(sweep_dir: Path) -> None:
    """Every JSON record in a job's data and reports folders is a JSON object (what collect reads):
    a broken or truncated ``meta.json`` (a killed job) is named, not a traceback."""
    import json

    for overrides in sorted(sweep_dir.rglob(".hydra/overrides.yaml")):
        job = overrides.parent.parent
        for sub in ("data", "reports"):
            for f in sorted((job / sub).rglob("*.json")) if (job / sub).is_dir() else []:
                try:
                    ok = isinstance(json.loads(f.read_text(encoding="utf-8")), dict)
                except (ValueError, UnicodeDecodeError, RecursionError):
                    ok = False
                if not ok:
                    raise ConfigError(
                        "sweep_dir",
                        str(sweep_dir),
                        f"job records that are JSON objects ({f} is not: re-run that job)",
                    )


def collect_main(cfg, collect) -> None:
    """``stages.collect``: gather a sweep folder with ``collect`` (the entry passes
    boostnet.report.collect.run: the pipeline does not import the report layer), one-line errors."""
    job_started()
    try:
        collect(_collect_args(cfg))
    except (ConfigError, MissingArtifactError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:  # an output path that is a file, a read-only folder, a full disk
        print(
            f"error: {exc.filename or ''}: {exc.strerror or exc}: expected a writable folder (out=...)",
            file=sys.stderr,
        )
        sys.exit(2)
