"""Helpers for stage tests: compose configs with Hydra's compose API, run stages as users do."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pandas as pd
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]


def make_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def run_stage(stage: str, *overrides: str, cwd=None, timeout=600):
    """``python -m stages.<stage> overrides...`` in a subprocess; returns CompletedProcess."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [
            sys.executable,
            "-m",
            f"stages.{stage}",
            *overrides,
            "hydra.run.dir=" + str(Path(cwd or ROOT) / ".hydra_run"),
        ],
        cwd=cwd or ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def files_under(path: Path) -> list[Path]:
    return sorted(p for p in Path(path).rglob("*") if p.is_file()) if Path(path).exists() else []


def make_fifo(tmp_path, name="pipe"):
    p = tmp_path / name
    os.mkfifo(p)
    return p


def is_fifo(p) -> bool:
    return stat.S_ISFIFO(os.lstat(p).st_mode)


PY_ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONDONTWRITEBYTECODE="1")


TINY = {
    "name": "tiny_step",
    "description": "40 ms at 95 V, the load 20 -> 10 ohm at 20 ms",
    "duration_s": 0.04,
    "vref_v": [[0.0, 95.0]],
    "load_ohm": [[0.0, 20.0], [0.02, 10.0]],
    "vin_v": [[0.0, 70.0]],
    "initial": {"vc_v": 95.0, "il_a": 6.5},
}


def py(*args, cwd=ROOT, timeout=300):
    return subprocess.run(
        [sys.executable, *args],
        cwd=cwd,
        env=PY_ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def one_line(r) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    return lines[0]


def run_evaluate(tmp_path, scenarios: str, controllers: str, *extra: str, data: str = "data") -> pd.DataFrame:
    """The evaluate stage as a user runs it, into ``tmp_path/data``; its metrics.parquet."""
    r = run_stage(
        "evaluate",
        f"evaluate.scenarios={scenarios}",
        f"evaluate.controllers={controllers}",
        "evaluate.literal_check=false",
        f"paths.data_dir={tmp_path / data}",
        f"paths.reports_dir={tmp_path / 'reports'}",
        *extra,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    return pd.read_parquet(tmp_path / data / "evaluate" / "metrics.parquet")
