"""The simulator of other commits beside this tree's, each measured in a fresh process.

A commit's ``boostnet`` is extracted with ``git archive`` into a temporary folder; each measurement
runs bench_sim's workload (``bench/`` from this tree) in its own ``python -P -c`` with that package
first on the path, so each imports its own ``boostnet`` cleanly. The runs are interleaved repeat by
repeat, the order rotating, so that every side sees the same machine load. The children hash their
final states: the table says whether two sides give byte-identical results.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from . import ratio_stats, stats

ROOT = Path(__file__).resolve().parents[1]

# One measurement in a fresh interpreter: a warm-up call (first-call costs out of the timing), then
# bench_sim's workload timed as bench_sim times it, and a hash of the final states.
CHILD = r"""
import gc, hashlib, json, sys, time
import numpy as np
import boostnet
from bench import bench_sim as bs
b, n = int(sys.argv[1]), int(sys.argv[2])
kind = sys.argv[3] if len(sys.argv) > 3 else "resistor"
if kind == "resistor":
    make = bs.make_scenarios
else:  # a third of each load as resistor, constant current and constant power (bench_microgrid)
    from bench import bench_microgrid as bm
    make = lambda b, n: bm.make_zip_scenarios(b, n, kind)
bs.run_vectorised(make(8, 20))
sc = make(b, n)
gc.collect()
t0 = time.perf_counter()
il, vc = bs.run_vectorised(sc)
dt = time.perf_counter() - t0
h = hashlib.sha256(np.ascontiguousarray(vc, np.float64).tobytes() + np.ascontiguousarray(il, np.float64).tobytes())
print(json.dumps({"wall_s": dt, "sha256": h.hexdigest(), "boostnet": boostnet.__file__}))
"""


def extract(dest: Path, commit: str, root: Path = ROOT) -> str | None:
    """``boostnet`` at ``commit`` into ``dest``; None when done, else why not (one line)."""
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "archive", "--format=tar", commit, "boostnet"],
            capture_output=True,
            check=False,
            timeout=120,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"git unavailable ({type(exc).__name__}: {exc})"
    if out.returncode != 0:
        msg = out.stderr.decode(errors="replace").strip().splitlines()
        return f"git archive {commit} failed ({msg[-1] if msg else f'exit {out.returncode}'})"
    with tarfile.open(fileobj=io.BytesIO(out.stdout)) as tf:
        tf.extractall(dest, filter="data")
    if not (dest / "boostnet" / "simulation.py").is_file():
        return f"git archive {commit} holds no boostnet/simulation.py"
    return None


def child_run(pythonpath: list[Path], args: list, cwd: Path, code: str = CHILD) -> dict:
    """One run of ``code`` in a fresh ``python -P`` (cwd without a boostnet): its last JSON line."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(p) for p in pythonpath))
    out = subprocess.run(
        [sys.executable, "-P", "-c", code, *map(str, args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if out.returncode != 0:
        raise RuntimeError(f"child run failed (exit {out.returncode}): {out.stderr.strip()[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def side_by_side(
    commits: list[str], sizes: list[tuple[int, int]], reps: int, code: str = CHILD, kind: str = "resistor"
) -> dict:
    """Rates (scen-periods/s) of every commit's simulator and this tree's (``current``), per batch
    size (B, periods), interleaved; ratios current / commit of the same repeat; the hashes.
    ``kind``: the workload's loads (``resistor``, or bench_microgrid's ``zip``). ``{"skipped": why}``
    when a commit cannot be extracted."""
    with tempfile.TemporaryDirectory(prefix="bench_base_") as tmp:
        tmp = Path(tmp)
        sides = {}
        for c in commits:
            d = tmp / c
            d.mkdir()
            why = extract(d, c, ROOT)
            if why is not None:
                return {"skipped": f"baseline {c} not measured: {why}"}
            sides[c] = ([d, ROOT], d)  # its boostnet, bench/ from this tree
        sides["current"] = ([ROOT], ROOT)
        work = tmp / "cwd"  # the children's cwd: holds no package
        work.mkdir()
        rate = {(k, b): [] for k in sides for b, _ in sizes}
        extra = {(k, b): [] for k in sides for b, _ in sizes}
        hashes = {(k, b): set() for k in sides for b, _ in sizes}
        names = list(sides)
        for rep in range(reps):
            order = names[rep % len(names) :] + names[: rep % len(names)]
            for b, n in sizes:
                for name in order:
                    pp, pkg_root = sides[name]
                    res = child_run(pp, [b, n] if kind == "resistor" else [b, n, kind], work, code)
                    where = Path(res["boostnet"]).resolve()
                    if not where.is_relative_to(pkg_root / "boostnet"):
                        raise RuntimeError(f"{name} run imported boostnet from {where}, not {pkg_root}")
                    rate[name, b].append(b * n / res["wall_s"])
                    extra[name, b].append(
                        {k: v for k, v in res.items() if k not in ("wall_s", "sha256", "boostnet")}
                    )
                    hashes[name, b].add(res["sha256"])
    out = {"commits": list(commits), "repeats": reps, "sizes": {}}
    for b, n in sizes:
        row = {"periods": n, "rate": {k: rate[k, b] for k in names}, "extra": {k: extra[k, b] for k in names}}
        row["ratio_vs"] = {c: ratio_stats(rate["current", b], rate[c, b]) for c in commits}
        row["sha256"] = {k: sorted(hashes[k, b]) for k in names}
        row["identical_to_current"] = {c: hashes[c, b] == hashes["current", b] for c in commits}
        row["ns_per_scen_period"] = {k: stats([1e9 / r for r in rate[k, b]], "ns") for k in names}
        out["sizes"][f"B={b}"] = row
    return out
