"""The long-horizon expert's pipeline (``make long``): expert data generation and the whole target.

* expert data: ``python -m stages.simulate variant=long`` (30 008 samples of eight episodes
  labelled by the C branch and bound, as many as the paper's data set), timed by the stage itself
  (``simulate/timing.json``) and as a process (start-up, the C build, lineage and writing
  included); target <= 60 s;
* with ``--full``: ``make long`` once, every artifact in a temporary folder (``LONG_DATA``,
  ``LONG_REPORTS``), or in ``$BOOSTNET_BENCH_LONG_KEEP`` (a folder that must not exist yet; it is
  kept, for the run's report); target <= 15 min.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from boostnet.text import plural

from . import load, stats, table

ROOT = Path(__file__).resolve().parents[1]
PY = (
    str(ROOT / ".venv" / "bin" / "python") if (ROOT / ".venv" / "bin" / "python").exists() else sys.executable
)


def _quiet(cmd: list[str]) -> None:
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)


def _simulate(tmp: Path, quick: bool) -> tuple[float, float, int]:
    extra = ["simulate.duration_s=0.1"] if quick else []
    t0 = time.perf_counter()
    _quiet(
        [PY, "-m", "stages.simulate", "variant=long", f"paths.data_dir={tmp}/data", "simulate.progress=false"]
        + [f"hydra.run.dir={tmp}/hydra", *extra]
    )
    wall = time.perf_counter() - t0
    timing = json.loads((tmp / "data" / "simulate" / "timing.json").read_text())
    meta = json.loads((tmp / "data" / "simulate" / "meta.json").read_text())
    return float(timing["wall_time_s"]), wall, int(meta["rows"])


def run(quick: bool = False, full: bool = False, repeats: int | None = None) -> dict:
    load_before = load()
    n = repeats or (1 if quick else 3)
    stage, proc, rows = [], [], 0
    for _ in range(n):
        with tempfile.TemporaryDirectory(prefix="bench_long_") as d:
            s, w, rows = _simulate(Path(d), quick)
            stage.append(s)
            proc.append(w)
    out_rows = [
        ["expert data (simulate, stage time)", f"{rows} samples", stats(stage, "s")],
        ["expert data (simulate, whole process)", f"{rows} samples", stats(proc, "s")],
    ]
    make_wall = None
    if full and not quick:
        keep = os.environ.get("BOOSTNET_BENCH_LONG_KEEP")
        if keep:
            Path(keep).mkdir(parents=True)  # refuses an existing folder: a kept run is never mixed
        with (
            contextlib.nullcontext(keep)
            if keep
            else tempfile.TemporaryDirectory(prefix="bench_long_make_") as d
        ):
            t0 = time.perf_counter()
            _quiet(
                [
                    "make",
                    "long",
                    f"LONG_DATA={d}/data",
                    f"LONG_REPORTS={d}/reports",
                    f"ARGS=hydra.run.dir={d}/hydra",
                ]
            )
            make_wall = time.perf_counter() - t0
        out_rows.append(["make long (one run)", "paper pipeline + DAgger part", stats([make_wall], "s")])
    return table(
        "long",
        "Long-horizon expert (make long)",
        ["what", "size", "time"],
        out_rows,
        (
            f"{plural(n, 'run')} of the simulate stage with variant=long (the C branch and bound expert of "
            "conf/expert/mpc_long.yaml); `make long` only with --full. "
            + ("Quick mode: 0.1 s of data. " if quick else "")
        ),
        targets={"expert data for the training samples": "<= 60 s", "make long": "<= 900 s (--full)"},
        summary={"simulate_s": stats(stage, "s"), "make_long_s": make_wall},
        load_before=load_before,
    )


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv, full="--full" in sys.argv), indent=1))
