"""Whole pipeline: ``make all`` wall time and peak memory, at scale=ci and (with --full) full scale,
plus a no-op re-run (everything up to date).

Runs in the repository with every artifact redirected to a fresh temporary folder
(``DATA=<tmp>/data REPORTS=<tmp>/reports ARGS="paths.data_dir=... paths.reports_dir=...
hydra.run.dir=<tmp>/hydra"``), so ``data/``, ``reports/`` and ``outputs/`` are never touched.
Peak memory two ways: the largest single process (``ru_maxrss`` from ``wait4`` on ``make``, the
number ``/usr/bin/time -v`` prints) and the largest sum of resident memory over the whole process
tree, sampled every 0.2 s from /proc (the search stage runs parallel workers).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from boostnet.text import plural

from . import load, run_measured, stats, table

ROOT = Path(__file__).resolve().parents[1]
STAMP = ".venv/.installed"  # the Makefile's install stamp
VENV_PY = ".venv/bin/python"  # the Makefile's $(PY)
STAGE_LOG_ENV = "BOOSTNET_BENCH_STAGE_LOG"
PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def _proc_table() -> dict[int, tuple[int, int]]:
    """pid -> (ppid, rss bytes) for every process readable in /proc."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            raw = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        rest = raw[raw.rfind(")") + 2 :].split()  # fields after "pid (comm)"
        try:
            out[int(d)] = (int(rest[1]), int(rest[21]) * PAGE)
        except (IndexError, ValueError):
            continue
    return out


def tree_rss(root: int) -> int:
    procs = _proc_table()
    kids: dict[int, list[int]] = {}
    for pid, (ppid, _) in procs.items():
        kids.setdefault(ppid, []).append(pid)
    total, todo = 0, [root]
    while todo:
        p = todo.pop()
        if p in procs:
            total += procs[p][1]
        todo.extend(kids.get(p, []))
    return total


def make_command(tmp: Path, scale: str | None, *extra: str) -> list[str]:
    args = [
        f"paths.data_dir={tmp / 'data'}",
        f"paths.reports_dir={tmp / 'reports'}",
        f"hydra.run.dir={tmp / 'hydra'}",
    ]
    if scale:
        args.append(f"scale={scale}")
    # -o: never remake the venv stamp (a newer pyproject.toml would start a pip install), and
    # do not rebuild anything because of it: the benchmark times the pipeline, not the install.
    return [
        "make",
        "--no-print-directory",
        "-o",
        STAMP,
        *extra,
        "all",
        f"DATA={tmp / 'data'}",
        f"REPORTS={tmp / 'reports'}",
        "ARGS=" + " ".join(args),
        # each stage through a tiny timer (one extra ~20 ms process per stage) for per-stage wall times
        f"PY={sys.executable} -m bench.bench_pipeline --time-stage {VENV_PY}",
    ]


def why_rebuild(tmp: Path, scale: str | None) -> list[str]:
    """make's own reasons (dry run, --debug=b) for anything it would redo: 'X is newer than Y'."""
    proc = subprocess.run(
        make_command(tmp, scale, "-n", "--debug=b"), cwd=ROOT, capture_output=True, text=True
    )
    lines = [ln.strip() for ln in proc.stdout.splitlines() if "newer than" in ln]
    if not lines:  # no newer prerequisite: a missing file (not the phony targets) is the reason
        lines = [ln.strip() for ln in proc.stdout.splitlines() if "does not exist" in ln and "/" in ln]
    return [ln.replace(str(tmp), "<tmp>") for ln in lines][:10]


def run_make(tmp: Path, scale: str | None, timeout_s: float) -> dict:
    """One ``make all`` into ``tmp``; wall time, peak memory, which stages ran, exit status."""
    cmd = make_command(tmp, scale)
    log = tmp / f"make_{scale or 'full'}_{int(time.time() * 1000)}.log"
    peak, done, threads = [0], threading.Event(), []

    def start_sampler(pid: int) -> None:
        def sample():
            while not done.is_set():
                try:
                    peak[0] = max(peak[0], tree_rss(pid))
                except Exception:  # noqa: BLE001 - sampling is best effort
                    pass
                done.wait(0.2)

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        threads.append(th)

    stage_log = tmp / f"stages_{int(time.time() * 1000)}.jsonl"
    env = dict(os.environ, **{STAGE_LOG_ENV: str(stage_log)})
    with open(log, "wb") as fh:
        r = run_measured(
            cmd,
            cwd=ROOT,
            env=env,
            stdout=fh,
            stderr=subprocess.STDOUT,
            timeout_s=timeout_s,
            on_start=start_sampler,
        )
    stage_wall = {}
    if stage_log.exists():
        for ln in stage_log.read_text().splitlines():
            rec = json.loads(ln)
            stage_wall[rec["stage"]] = rec["wall_s"]
    done.set()
    for th in threads:
        th.join()
    text = log.read_text(errors="replace")
    stages = re.findall(r"-m stages\.(\w+)", text)
    return {
        "command": " ".join(cmd).replace(str(tmp), "<tmp>"),
        "rc": r["rc"],
        "wall_s": r["wall_s"],
        "max_rss_mb": r["max_rss_mb"],
        "tree_rss_peak_mb": peak[0] / 2**20,
        "stages_run": stages,
        "stage_wall_s": stage_wall,
        "timed_out": r["timed_out"],
        "tail": [ln.replace(str(tmp), "<tmp>") for ln in text.strip().splitlines()[-5:]],
    }


def preflight() -> str | None:
    """Why the pipeline cannot be timed here (None if it can)."""
    if shutil.which("make") is None:
        return "no make"
    if not (ROOT / STAMP).exists():
        return f"{STAMP} missing: run `make install` first (the benchmark never installs)"
    if not (ROOT / "stages").is_dir():
        return "no stages/ package"
    return None


def glance_check(claims: Path) -> dict:
    """``tools/glance.py --check README.md <claims>``: does README quote this run's verdicts?"""
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "glance.py"), "--check", str(ROOT / "README.md"), str(claims)],
        capture_output=True,
        text=True,
        check=False,
    )
    lines = (r.stdout + r.stderr).strip().splitlines()
    return {
        "rc": r.returncode,
        "lines": [ln.replace(str(claims.parent.parent), "<tmp>") for ln in lines][:60],
    }


def repeated(name: str, scale: str | None, timeout: float, repeats: int) -> tuple[list[dict], list[dict]]:
    """``repeats`` x (a fresh ``make all`` into its own temporary folder, then the no-op re-run there)."""
    firsts, noops = [], []
    for _ in range(repeats):
        tmp = Path(tempfile.mkdtemp(prefix=f"boostnet_pipeline_{name}_"))
        try:
            first = run_make(tmp, scale, timeout)
            firsts.append(first)
            if first["rc"] == 0 and scale is None:  # full scale: README's glance table against this run
                first["glance_check"] = glance_check(tmp / "reports" / "claims.json")
            if first["rc"] == 0:
                reasons = why_rebuild(tmp, scale)
                noop = run_make(tmp, scale, 600.0)
                noop["why_rebuilt"] = reasons
                noops.append(noop)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        if first["rc"] != 0:
            break  # a failing pipeline is reported once, not re-run
    return firsts, noops


def row(label: str, runs: list[dict], target: str, ok: bool, none: str = "-") -> list:
    """One table row over repeated runs: worst exit status, median [min-max] wall time, largest memory."""
    return [
        label,
        max(r["rc"] if r["rc"] is not None else -1 for r in runs),
        " ".join(runs[0]["stages_run"]) or none,
        stats([r["wall_s"] for r in runs], "s"),
        max((r["max_rss_mb"] or 0.0) for r in runs),
        max(r["tree_rss_peak_mb"] for r in runs),
        target,
        ok,
    ]


def run(quick: bool = False, full: bool = False, skip: bool = False, repeats: int = 3) -> dict:
    before = load()
    cols = [
        "run",
        "exit",
        "stages run",
        "wall (s)",
        "max RSS one process (MB)",
        "peak RSS process tree (MB)",
        "target",
        "meets",
    ]
    targets = {"full_wall_s": 480.0, "full_peak_mb": 2048.0, "ci_wall_s": 60.0, "noop_wall_s": 3.0}
    why = "skipped (--quick)" if quick else "skipped (--skip-pipeline)" if skip else preflight()
    if why:
        return table(
            "pipeline",
            "Whole pipeline (make all)",
            cols,
            [],
            f"Not run: {why}.",
            targets=targets,
            summary={"skipped": why},
            load_before=before,
        )
    if repeats < 1:
        raise ValueError(f"pipeline repeats must be >= 1, got {repeats}")
    rows, summary = [], {}
    plan = [("ci", "ci", 600.0, f"<= {targets['ci_wall_s']:g} s")]
    if full:
        plan.append(("full", None, 3600.0, f"<= {targets['full_wall_s']:g} s, <= 2 GB"))
    for name, scale, timeout, target in plan:
        firsts, noops = repeated(name, scale, timeout, repeats)
        limit = targets["ci_wall_s"] if name == "ci" else targets["full_wall_s"]
        wall = stats([r["wall_s"] for r in firsts], "s")["median"]
        ok = (
            all(r["rc"] == 0 for r in firsts)
            and wall <= limit
            and (name == "ci" or max(r["tree_rss_peak_mb"] for r in firsts) <= targets["full_peak_mb"])
        )
        rows.append(row(f"make all (scale={name})", firsts, target, ok))
        summary[name] = firsts[0]
        summary[f"{name}_runs"] = firsts
        if noops:
            noop_wall = stats([r["wall_s"] for r in noops], "s")["median"]
            noop_ok = all(r["rc"] == 0 for r in noops) and noop_wall <= targets["noop_wall_s"]
            rows.append(
                row(
                    f"no-op re-run (scale={name})",
                    noops,
                    f"<= {targets['noop_wall_s']:g} s",
                    noop_ok,
                    none="none",
                )
            )
            summary[f"{name}_noop"] = noops[0]
            summary[f"{name}_noop_runs"] = noops
    imp = import_cost_s()
    imp_txt = f"{imp:.2g} s" if imp is not None else "not"
    stage_txt = (
        "; ".join(
            f"{name} (first run): "
            + ", ".join(f"{k} {v:.1f} s" for k, v in summary[name].get("stage_wall_s", {}).items())
            for name, *_ in plan
            if name in summary
        )
        or "not recorded"
    )
    summary["import_cost_s"] = imp
    note = (
        f"Median [min-max] of {plural(repeats, 'run')} each, every run a fresh make all into its own temporary folder "
        "(deleted afterwards; make -o .venv/.installed, no reinstall), then the no-op re-run in that folder; "
        "exit = the worst, memory = the largest over the runs; the target is met by the median. Max RSS one "
        "process = ru_maxrss of the largest stage (what /usr/bin/time -v reports); "
        "process tree = summed RSS sampled every 0.2 s (parallel search workers add up; short spikes can be "
        "missed). What limits it: each stage is a fresh Python process that pays the imports (numpy, scipy, "
        f"pandas, pyarrow, sklearn, torch, hydra, matplotlib: {imp_txt} measured), then its own work; "
        "per-stage "
        f"wall time: {stage_txt}. The no-op re-run is make's timestamp check only, and re-runs stages if any "
        "source or config changed in between. " + ("" if full else "Full scale not run (pass --full).")
    )
    gc = summary.get("full", {}).get("glance_check")
    if gc is not None:
        note += (
            " README's glance table (tools/glance.py --check) "
            + {0: "matches", 1: "differs from"}.get(gc["rc"], "could not be compared with")
            + " this full-scale run's claims.json"
            + (
                "."
                if gc["rc"] == 0
                else f": {plural(len([x for x in gc['lines'] if x.startswith('+|')]), 'row')} differ."
            )
        )
    for name in ("ci", "full"):
        redone = [r for r in summary.get(f"{name}_noop_runs", []) if r["stages_run"]]
        nz = redone[0] if redone else None
        if nz:
            note += (
                f" The scale={name} no-op re-run redid {plural(len(nz['stages_run']), 'stage')}; make's reasons: "
                + ("; ".join(nz["why_rebuilt"][:3]) or "none printed")
                + "."
            )
    return table(
        "pipeline",
        "Whole pipeline (make all)",
        cols,
        rows,
        note,
        targets=targets,
        summary=summary,
        load_before=before,
    )


def import_cost_s() -> float | None:
    """Wall time of a fresh interpreter importing what every stage imports (paid once per stage)."""
    code = "import numpy, scipy, pandas, pyarrow, sklearn, torch, hydra, matplotlib"
    r = run_measured(
        [str(ROOT / VENV_PY), "-c", code],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout_s=120,
    )
    return r["wall_s"] if r["rc"] == 0 else None


def _time_stage(cmd: list[str]) -> int:
    """``--time-stage CMD...``: run CMD, append {stage, wall_s, rc} to $BOOSTNET_BENCH_STAGE_LOG."""
    t0 = time.perf_counter()
    rc = subprocess.call(cmd)
    log = os.environ.get(STAGE_LOG_ENV)
    if log:
        stage = next((a.split(".", 1)[1] for a in cmd if a.startswith("stages.")), " ".join(cmd[:3]))
        with open(log, "a") as fh:
            fh.write(json.dumps({"stage": stage, "wall_s": time.perf_counter() - t0, "rc": rc}) + "\n")
    return rc


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--time-stage":
        sys.exit(_time_stage(sys.argv[2:]))
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    print(json.dumps(run(full=args.full), indent=1, default=str))
