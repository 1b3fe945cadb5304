"""Benchmarks of boostnet (issue 7). Entry point: ``python -m bench.run [--quick]``.

Shared helpers of the benchmark modules: repeated timing with median and spread, the load
average, and the table format every section returns::

    {"key": "sim", "title": ..., "columns": [...], "rows": [[...], ...], "note": "what limits it",
     "targets": {...}, "summary": {...machine-readable...}, "load_before": [..], "load_after": [..]}

A cell that is a measured figure is a dict ``{"median", "min", "max", "q1", "q3", "n", "unit"}``
(see :func:`stats`); bench.md prints it as ``median [min-max]``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import time
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]


def load() -> list[float]:
    """1-, 5- and 15-minute load averages (other processes on the same cores inflate timings)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover - not on Linux
        return [float("nan")] * 3


def quick_main(run, description: str | None) -> None:
    """Command line of a single-section module: ``python -m bench.<module> [--quick]`` prints
    ``run(quick)`` as JSON."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--quick", action="store_true")
    print(json.dumps(run(ap.parse_args().quick), indent=1, default=str))


def stats(samples, unit: str = "", scale: float = 1.0) -> dict:
    """Median, min, max and quartiles of repeated measurements (times ``scale``)."""
    a = np.asarray(list(samples), dtype=np.float64) * scale
    if a.size == 0:
        return {"median": None, "min": None, "max": None, "q1": None, "q3": None, "n": 0, "unit": unit}
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    return {
        "median": float(med),
        "min": float(a.min()),
        "max": float(a.max()),
        "q1": float(q1),
        "q3": float(q3),
        "n": int(a.size),
        "unit": unit,
    }


def is_stat(x) -> bool:
    return isinstance(x, dict) and "median" in x and "n" in x


def ratio_stats(num, den, unit: str = "x") -> dict:
    """Per-repeat ratios of two series measured side by side (same repeat index)."""
    return stats([a / b for a, b in zip(num, den) if b], unit)


def wall(fn, *args, **kwargs) -> float:
    """Wall time of one call (garbage collected before, so a collection does not land inside)."""
    gc.collect()
    t0 = time.perf_counter()
    fn(*args, **kwargs)
    return time.perf_counter() - t0


def per_call(fn, argsets: list, target_s: float = 0.1, repeats: int = 5) -> list[float]:
    """Seconds per call of ``fn(*args)``, cycling through ``argsets``; one value per repeat.

    The number of calls per repeat is chosen so that a repeat lasts about ``target_s``.
    """
    m = len(argsets)
    fn(*argsets[0])
    t0 = time.perf_counter()
    calls = 0
    while time.perf_counter() - t0 < min(0.02, target_s / 5) or calls < 3:
        fn(*argsets[calls % m])
        calls += 1
    est = (time.perf_counter() - t0) / calls
    n = max(3, int(target_s / max(est, 1e-9)))
    out = []
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            t0 = time.perf_counter()
            for j in range(n):
                fn(*argsets[j % m])
            out.append((time.perf_counter() - t0) / n)
    finally:
        gc.enable()
    return out


def fmt(x, digits: int = 3) -> str:
    """A cell as text: stats as 'median [min-max]', floats to ``digits`` significant figures."""
    if is_stat(x):
        if x["n"] == 0 or x["median"] is None:
            return "-"
        if x["n"] == 1:
            return _num(x["median"], digits)
        return f"{_num(x['median'], digits)} [{_num(x['min'], digits)}-{_num(x['max'], digits)}]"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return _num(x, digits)
    if x is None:
        return "-"
    return str(x)


def _num(v: float, digits: int) -> str:
    if v is None or not np.isfinite(v):
        return "-"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 10**digits or a < 1e-3:
        return f"{v:.{max(digits - 1, 0)}e}"
    return f"{v:.{digits}g}"


def table(
    key: str,
    title: str,
    columns: list[str],
    rows: list[list],
    note: str,
    targets: dict | None = None,
    summary: dict | None = None,
    load_before=None,
    extra: dict | None = None,
) -> dict:
    """One benchmark section in the common format (see the module docstring)."""
    out = {
        "key": key,
        "title": title,
        "columns": list(columns),
        "rows": [list(r) for r in rows],
        "note": note,
        "targets": dict(targets or {}),
        "summary": dict(summary or {}),
        "load_before": load_before,
        "load_after": load(),
    }
    if extra:
        out.update(extra)
    return out


def check_table(t: dict) -> None:
    """Raise AssertionError unless ``t`` is a well-formed section (used by the smoke test)."""
    for k in ("key", "title", "columns", "rows", "note", "targets", "summary", "load_after"):
        assert k in t, f"section lacks {k!r}"
    assert t["columns"] and all(isinstance(c, str) for c in t["columns"])
    assert isinstance(t["note"], str) and t["note"].strip()
    for r in t["rows"]:
        assert len(r) == len(t["columns"]), (
            f"{t['key']}: row {r} has {len(r)} cells, {len(t['columns'])} columns"
        )
        for c in r:
            if is_stat(c) and c["n"] > 0:
                assert c["min"] <= c["median"] <= c["max"], c


# A tiny launcher between the benchmark process and a measured command. A child's ru_maxrss on
# Linux starts from the RSS of the process it was forked from (the memory high-water mark of the
# pre-exec image is kept), so a command spawned straight from this ~0.6 GB process would never
# report less than that. The launcher is small, so what it reports is the command's own peak (the
# same mechanism as /usr/bin/time -v, which may be absent).
_LAUNCHER = (
    "import json, os, subprocess, sys, time\n"
    "t0 = time.perf_counter()\n"
    "p = subprocess.Popen(sys.argv[2:])\n"
    "_, st, ru = os.wait4(p.pid, 0)\n"
    "rc = os.waitstatus_to_exitcode(st)\n"
    "open(sys.argv[1], 'w').write(json.dumps([rc, time.perf_counter() - t0, ru.ru_maxrss]))\n"
    "sys.exit(0 if rc == 0 else 1)\n"
)


def run_measured(
    cmd: list[str],
    *,
    cwd=None,
    env=None,
    stdout=None,
    stderr=None,
    timeout_s: float | None = None,
    on_start=None,
) -> dict:
    """Run ``cmd`` through the launcher: {rc, wall_s, max_rss_mb (largest process, descendants included)}.

    ``on_start(pid)`` is called with the launcher's pid (e.g. to sample the process tree). On timeout the
    whole process group is killed and rc is None.
    """
    import json as _json
    import signal
    import subprocess
    import sys
    import tempfile

    with tempfile.NamedTemporaryFile("r", suffix=".json", delete=False) as fh:
        res_path = fh.name
    try:
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-c", _LAUNCHER, res_path, *cmd],
            cwd=cwd,
            env=env,
            stdout=stdout,
            stderr=stderr,
            start_new_session=True,
        )
        if on_start is not None:
            on_start(proc.pid)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return {"rc": None, "wall_s": time.perf_counter() - t0, "max_rss_mb": None, "timed_out": True}
        try:
            rc, wall_s, maxrss_kb = _json.loads(open(res_path).read())
        except (OSError, ValueError):
            return {
                "rc": proc.returncode,
                "wall_s": time.perf_counter() - t0,
                "max_rss_mb": None,
                "timed_out": False,
            }
        return {"rc": rc, "wall_s": wall_s, "max_rss_mb": maxrss_kb / 1024.0, "timed_out": False}
    finally:
        os.unlink(res_path)


def git_commit() -> str:
    """The commit measured, with ``+dirty`` when tracked files differ from it ("?" outside git)."""
    import subprocess

    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=_ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=_ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"
    return head + ("+dirty" if dirty else "")
