"""The report's environment table (versions, git revision) and writing its files."""

from __future__ import annotations

import json
import platform
import re
import sys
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


#: in figures/: the names of the figures the report wrote (and only those), so that a later run can
#: remove the ones it no longer makes without touching anyone else's files there (bench's figures)
MANIFEST = ".manifest.json"
_FIGURE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\.png")


def _listed(fig_dir: Path) -> set[str]:
    """The figures an earlier report listed; an unreadable or odd manifest lists none (nothing removed)."""
    try:
        names = json.loads((fig_dir / MANIFEST).read_text(encoding="utf-8")).get("figures")
    except (OSError, ValueError, AttributeError):
        return set()
    if not isinstance(names, list):
        return set()
    return {n for n in names if isinstance(n, str) and _FIGURE_NAME.fullmatch(n)}


def _remove_stale(fig_dir: Path, reports_dir: Path, names) -> list[Path]:
    if not fig_dir.resolve().is_relative_to(reports_dir.resolve()):
        return []  # figures/ leads out of reports_dir: not the report's to clean
    removed = []
    for n in sorted(names):
        p = fig_dir / n
        if p.is_file() and not p.is_symlink():  # a link there is not what the report wrote
            p.unlink(missing_ok=True)
            removed.append(p)
    return removed


_OWN_FILES = ("report.md", "report.html", "metrics.json", "claims.json")


def _remove_orphan_temporaries(reports_dir: Path, fig_dir: Path) -> None:
    """A report killed while writing leaves ``.<name>.<random>.tmp`` (artifact_io's atomic write);
    remove those of the report's own files, and nothing else."""
    for d, names in ((reports_dir, _OWN_FILES), (fig_dir, None)):
        if not d.is_dir() or d.is_symlink():
            continue
        for tmp in d.glob(".*.tmp"):
            m = re.fullmatch(r"\.(.+)\.[A-Za-z0-9_]+\.tmp", tmp.name)
            own = m and (
                m.group(1) in names
                if names
                else (m.group(1) == MANIFEST or _FIGURE_NAME.fullmatch(m.group(1)))
            )
            if own and tmp.is_file() and not tmp.is_symlink():
                tmp.unlink()


def write_report(rep: Report, reports_dir) -> list[Path]:
    """Write the report whole: its figures, then report.md / report.html / metrics.json that show them,
    then remove the figures an earlier run made and this one did not (listed in ``figures/MANIFEST``).
    Each file is written atomically; the manifest lists the union of old and new figures until the end,
    so a run that fails midway leaves nothing unlisted and removes nothing the pages still show.
    Warnings of the report (``rep.warnings``) go to stderr, one line each."""
    reports_dir = Path(reports_dir)
    fig_dir = reports_dir / "figures"
    _remove_orphan_temporaries(reports_dir, fig_dir)
    bad = [n for n in rep.figures if not _FIGURE_NAME.fullmatch(n)]
    if bad:
        raise ValueError(f"figure names must be plain PNG file names: {bad}")
    targets = [fig_dir / MANIFEST, *(fig_dir / n for n in rep.figures)]
    targets += [reports_dir / n for n in ("report.md", "report.html", "metrics.json", "claims.json")]
    for t in targets:  # a device node or FIFO there: refused before anything is written
        artifact_io.check_target(t, "paths.reports_dir")
    old, new = _listed(fig_dir), set(rep.figures)
    artifact_io.write_json({"figures": sorted(old | new)}, fig_dir / MANIFEST)
    written = [artifact_io.write_bytes(data, fig_dir / name) for name, data in sorted(rep.figures.items())]
    written.append(artifact_io.write_text(rep.markdown, reports_dir / "report.md"))
    written.append(artifact_io.write_text(rep.html, reports_dir / "report.html"))
    written.append(artifact_io.write_json(rep.metrics, reports_dir / "metrics.json"))
    # the claims table as data: README's "Results at a glance" is rendered from it (tools/glance.py)
    claims = [
        {
            k: getattr(c, k)
            for k in ("key", "claim", "source", "paper", "measured", "criterion", "verdict", "reason")
        }
        for c in rep.claims
    ]
    written.append(artifact_io.write_json({"claims": claims}, reports_dir / "claims.json"))
    written.append(artifact_io.write_json({"figures": sorted(new)}, fig_dir / MANIFEST))
    _remove_stale(fig_dir, reports_dir, old - new)
    for w in rep.warnings:
        print(w, file=sys.stderr)
    return written
