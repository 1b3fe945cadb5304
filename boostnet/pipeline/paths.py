"""Where the project, its config and its artifacts are (relative paths resolve against the root)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONF_DIR = ROOT / "conf"
SCENARIO_DIR = CONF_DIR / "scenario"


def project_path(p) -> Path:
    """Relative config paths resolve against the project root, never Hydra's run directory."""
    p = Path(str(p))
    return p if p.is_absolute() else ROOT / p


def data_dir(cfg) -> Path:
    return project_path(cfg.paths.data_dir)


def reports_dir(cfg) -> Path:
    return project_path(cfg.paths.reports_dir)
