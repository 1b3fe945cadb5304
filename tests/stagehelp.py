"""Helpers for stage tests: compose configs with Hydra's compose API, run stages as users do."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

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
