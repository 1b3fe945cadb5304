"""The report's environment table (versions, git revision) and writing its files."""

from __future__ import annotations

import platform
import re
from importlib import metadata
from pathlib import Path

from .. import artifact_io
from .build import Report

PACKAGES = ("numpy", "torch", "scikit-learn", "scipy", "pandas", "matplotlib", "hydra-core")


def git_revision(root) -> str:
    """Short hash of HEAD, read from the .git folder (no subprocess); 'unknown' if unavailable."""
    try:
        git = Path(root) / ".git"
        if git.is_file():  # worktree / submodule: "gitdir: <path>"
            m = re.match(r"gitdir:\s*(.+)", git.read_text().strip())
            git = (Path(root) / m.group(1)).resolve() if m else git
        common = git
        if (git / "commondir").is_file():
            common = (git / (git / "commondir").read_text().strip()).resolve()
        head = (git / "HEAD").read_text().strip()
        sha = head
        if head.startswith("ref:"):
            ref = head[4:].strip()
            sha = ""
            for base in (git, common):
                if (base / ref).is_file():
                    sha = (base / ref).read_text().strip()
                    break
            if not sha and (common / "packed-refs").is_file():
                for line in (common / "packed-refs").read_text().splitlines():
                    parts = line.split()
                    if len(parts) == 2 and parts[1] == ref:
                        sha = parts[0]
        return sha[:7] if re.fullmatch(r"[0-9a-f]{40}", sha) else "unknown"
    except OSError:
        return "unknown"


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "not installed"


def environment(root, seed, scale, extra: dict | None = None) -> dict:
    env = {"python": platform.python_version()}
    env.update({p: _version(p) for p in PACKAGES})
    env.update(
        {"boostnet": _version("boostnet"), "seed": seed, "scale": scale, "git revision": git_revision(root)}
    )
    env.update(extra or {})
    return env


def write_report(rep: Report, reports_dir) -> list[Path]:
    reports_dir = Path(reports_dir)
    written = [
        artifact_io.write_bytes(data, reports_dir / "figures" / name)
        for name, data in sorted(rep.figures.items())
    ]
    written.append(artifact_io.write_text(rep.markdown, reports_dir / "report.md"))
    written.append(artifact_io.write_text(rep.html, reports_dir / "report.html"))
    written.append(artifact_io.write_json(rep.metrics, reports_dir / "metrics.json"))
    return written
