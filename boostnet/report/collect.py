"""collect: one table, one summary and one plot from a Hydra sweep folder (``stages.collect``).

    python -m stages.collect sweep_dir=multirun/mismatch      # -> <sweep_dir>/collect/

Every job's metrics (boostnet.report.sweep.collect) go to ``<out>/sweep.parquet`` (long form, the
job's overrides as columns) and ``sweep.csv``, a report section to ``summary.md`` with
``sweep.png`` and the sweep's description to ``info.json``; ``out`` defaults to
``<sweep_dir>/collect``. Relative paths resolve against the current directory (where Hydra put the
sweep). The arguments are Hydra overrides of ``conf/collect.yaml``.
"""

from __future__ import annotations

from pathlib import Path

from boostnet import artifact_io
from boostnet.text import plural

from . import sweep


def run(args: dict) -> dict:
    sweep_dir = Path(args["sweep_dir"])
    out = Path(args["out"]) if args["out"] else sweep_dir / "collect"
    for name in ("sweep.parquet", "sweep.csv", "sweep.png", "summary.md", "info.json"):
        artifact_io.check_target(out / name, "out")  # before anything is written
    table, info = sweep.collect(sweep_dir)
    artifact_io.write_parquet(table, out / "sweep.parquet")
    artifact_io.write_text(table.to_csv(index=False), out / "sweep.csv")
    sweep.plot_sweep(table, info, out / "sweep.png", dpi=args["dpi"])
    artifact_io.write_text(sweep.summary_markdown(table, info, "sweep.png"), out / "summary.md")
    artifact_io.write_json(info, out / "info.json")
    swept = ", ".join(f"{k} x{len(v)}" for k, v in info["swept"].items()) or "nothing swept"
    bad = f", {len(info['empty'])} without metrics" if info["empty"] else ""
    print(f"collect: {plural(len(info['jobs']), 'job')} ({swept}{bad}), {plural(len(table), 'row')} -> {out}")
    return info
