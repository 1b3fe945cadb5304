"""collect: one table, one summary and one plot from a Hydra sweep folder; DVC plot data.

    python -m stages.collect sweep_dir=multirun/mismatch      # -> <sweep_dir>/collect/
    python -m stages.collect data_dir=data out=reports/plots  # CSV plot data for `dvc plots`

With ``sweep_dir``: every job's metrics (boostnet.sweep.collect) go to ``<out>/sweep.parquet`` (long
form, the job's overrides as columns) and ``sweep.csv``, a report section to ``summary.md`` with
``sweep.png`` and the sweep's description to ``info.json``; ``out`` defaults to ``<sweep_dir>/collect``.
With ``data_dir``: the CSV files of boostnet.sweep.plot_data go to ``out`` (default
``reports/plots``). Relative paths resolve against the current directory (where Hydra put the
sweep). Bad arguments end with one line on stderr and exit status 2.

This module also holds the Hydra callbacks that the sweep configs name (``hydra.callbacks``):
:class:`SeedInputs` (``conf/paths/sweep.yaml``) and :class:`MismatchScenarios`
(``conf/sweep/mismatch.yaml``). It imports nothing heavy at module level: Hydra loads it in every
sweep.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

KEYS = {"sweep_dir": None, "data_dir": None, "out": None, "dpi": 100}


class SeedInputs(Callback):
    """Before each job: copy the upstream stage folders of ``paths.seed_from`` into its data folder.

    With ``paths=sweep`` every job has an empty data folder of its own; a sweep of one stage (say
    ``python -m stages.search -m paths=sweep paths.seed_from=data search.rule=one_se,best``) needs
    the folders upstream of it. ``paths.seed_from: null`` (the ``paths=sweep`` default) copies
    nothing: a whole-pipeline sweep makes every folder itself.
    """

    def on_job_start(self, config: DictConfig, **kwargs) -> None:
        from boostnet.sweep import seed_inputs

        from ._common import data_dir, project_path

        seed = OmegaConf.select(config, "paths.seed_from")
        if seed is None:
            return
        seed_inputs(str(config.hydra.job.name), project_path(seed), data_dir(config))


class MismatchScenarios(Callback):
    """Before each job: write the mismatched scenarios that ``evaluate.scenarios`` names.

    Every ``evaluate.scenarios`` entry inside the job's output folder is written from the shipped
    scenario of the same name, with the true L and C at ``mismatch.l_scale`` / ``mismatch.c_scale``
    times the shipped ones (boostnet.sweep.write_mismatch_scenarios).
    """

    def on_job_start(self, config: DictConfig, **kwargs) -> None:
        from boostnet.sweep import write_mismatch_scenarios

        from ._common import SCENARIO_DIR, plant_model

        out = Path(str(config.hydra.runtime.output_dir)).resolve()
        targets = [Path(str(s)) for s in config.evaluate.scenarios]
        targets = [t for t in targets if t.is_absolute() and out in t.resolve().parents]
        write_mismatch_scenarios(
            targets,
            SCENARIO_DIR,
            plant_model(config),
            OmegaConf.select(config, "mismatch.l_scale", default=1.0),
            OmegaConf.select(config, "mismatch.c_scale", default=1.0),
        )


def parse_args(argv: list[str]) -> dict:
    from boostnet.errors import ConfigError

    args = dict(KEYS)
    for a in argv:
        key, eq, val = a.partition("=")
        if not eq or key not in KEYS:
            raise ConfigError("argument", a, f"key=value with a key from {sorted(KEYS)}")
        args[key] = val
    if (args["sweep_dir"] is None) == (args["data_dir"] is None):
        raise ConfigError("arguments", " ".join(argv), "exactly one of sweep_dir=... or data_dir=...")
    try:
        args["dpi"] = int(args["dpi"])
    except ValueError:
        raise ConfigError("dpi", args["dpi"], "an integer") from None
    return args


def run(args: dict) -> dict:
    from boostnet import artifact_io, sweep

    if args["data_dir"] is not None:
        out = Path(args["out"] or "reports/plots")
        written = sweep.plot_data(Path(args["data_dir"]), out)
        print(f"collect: {len(written)} plot data files -> {out}")
        return {"written": [str(p) for p in written]}
    sweep_dir = Path(args["sweep_dir"])
    out = Path(args["out"]) if args["out"] else sweep_dir / "collect"
    table, info = sweep.collect(sweep_dir)
    artifact_io.write_parquet(table, out / "sweep.parquet")
    artifact_io.write_text(table.to_csv(index=False), out / "sweep.csv")
    sweep.plot_sweep(table, info, out / "sweep.png", dpi=args["dpi"])
    artifact_io.write_text(sweep.summary_markdown(table, info, "sweep.png"), out / "summary.md")
    artifact_io.write_json(info, out / "info.json")
    swept = ", ".join(f"{k} x{len(v)}" for k, v in info["swept"].items()) or "nothing swept"
    bad = f", {len(info['empty'])} without metrics" if info["empty"] else ""
    print(f"collect: {len(info['jobs'])} jobs ({swept}{bad}), {len(table)} rows -> {out}")
    return info


def main(argv: list[str] | None = None) -> None:
    from boostnet.errors import ConfigError

    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if argv else 2)
    try:
        run(parse_args(argv))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
