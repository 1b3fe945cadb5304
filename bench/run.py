"""Run every benchmark and write ``reports/bench.json`` and ``reports/bench.md`` (issue 7).

    python -m bench.run                   # all sections, pipeline at scale=ci, 3 runs (~8 min on 2 cores)
    python -m bench.run --quick           # tiny sizes, pipeline skipped (smoke run, < 20 s)
    python -m bench.run --full            # + the full-scale `make all`, 3 runs (about 25 min in all)
    python -m bench.run --skip-pipeline   # no `make all` at all
    python -m bench.run --only decision,sim   # a subset, merged into an existing bench.json
    python -m bench.run --render          # rewrite bench.md from bench.json (+ bench_export.json)

Sections: sim (simulator throughput vs the scalar loop), microgrid (resistor-only throughput against
the commit before the DC-microgrid loads, in fresh processes; the ZIP loads' cost and their
integrator's error against solve_ivp), accuracy (exact plant vs Euler), long
(make long: the long-horizon expert's data generation, and with --full the whole target),
peers_ngspice (ngspice against boostnet's simulator: wall time and error, one run and batched),
peers_gym (boostnet's MPC and network in uppaal-gym's DCDCBoostConverter-v0: safety, length, cost),
embedded (instructions per decision of the network and both experts on an emulated Cortex-M4),
trainer (BR epoch time, sklearn MLP beside it), decision (MPC horizon vs ANN decision cost, with
``reports/figures/decision_cost.png``), pipeline (make all wall time and memory), scaling
(simulate and BR epoch time vs data size). Each figure is the median of repeated runs with its
min-max spread; each ratio is taken between measurements made side by side in this process.
The machine's load average is recorded before and after each section: timings on shared cores
are inflated and noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path

from boostnet import artifact_io
from boostnet.text import noun

from . import check_table, fmt, git_commit, load

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = (
    "sim",
    "sim_commits",
    "microgrid",
    "accuracy",
    "trainer",
    "decision",
    "pipeline",
    "scaling",
    "long",
    "peers_ngspice",
    "peers_gym",
    "embedded",
)


def environment() -> dict:
    import numpy
    import scipy
    import sklearn
    import torch

    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "torch": torch.__version__,
        "sklearn": sklearn.__version__,
    }


def run_section(name: str, args, out_dir: Path) -> dict:
    if name == "sim":
        from . import bench_sim

        return bench_sim.run(args.quick, args.repeats)
    if name == "sim_commits":
        from . import bench_sim

        return bench_sim.run_commits(args.quick, args.repeats)
    if name == "microgrid":
        from . import bench_microgrid

        return bench_microgrid.run(args.quick, args.repeats)
    if name == "accuracy":
        from . import bench_accuracy

        return bench_accuracy.run(args.quick, args.repeats)
    if name == "trainer":
        from . import bench_scaling

        return bench_scaling.trainer(args.quick, args.repeats, threads=args.threads)
    if name == "decision":
        from . import bench_decision

        return bench_decision.run(
            args.quick, args.repeats, figure_path=out_dir / "figures" / "decision_cost.png"
        )
    if name == "pipeline":
        from . import bench_pipeline

        return bench_pipeline.run(
            quick=args.quick, full=args.full, skip=args.skip_pipeline, repeats=args.pipeline_repeats
        )
    if name == "scaling":
        from . import bench_scaling

        return bench_scaling.scaling(
            args.quick, args.repeats, threads=args.threads, max_samples=args.max_samples
        )
    if name == "long":
        from . import bench_long

        return bench_long.run(quick=args.quick, full=args.full)
    if name == "peers_ngspice":
        from . import bench_peers_ngspice

        return bench_peers_ngspice.run(args.quick, args.repeats)
    if name == "peers_gym":
        from . import bench_peers_gym

        return bench_peers_gym.section(args.quick)
    if name == "embedded":
        from . import bench_embedded

        return bench_embedded.run(args.quick, data_dir=ROOT / "data")
    raise ValueError(name)


def markdown(doc: dict, out_dir: Path | None = None) -> str:
    """bench.md from a bench.json document; ``out_dir`` (default: where it was measured) holds
    bench_export.json. Figure links stay relative to the measured output folder's layout."""
    env = doc["environment"]
    lines = [
        "# Benchmarks",
        "",
        (
            f"`{doc['command']}` ({doc['mode']} mode), {doc['finished']}, {doc['wall_s']:.0f} s, "
            f"commit {doc.get('commit', 'not recorded')}."
        ),
        (
            f"Machine: {env['cpu']}, {env['cpu_count']} CPUs; Python {env['python']}, numpy {env['numpy']}, "
            f"torch {env['torch']}, scikit-learn {env['sklearn']}."
        ),
        (
            f"Load average (1/5/15 min) at start {doc['load_start']}, at end {doc['load_end']}. Timings on "
            "shared "
            "cores are inflated and noisy: compare ratios (measured side by side) rather than absolute "
            "numbers."
        ),
        "",
        "Cells: median [min-max] over the repeats stated in each note.",
    ]
    commits = sorted({t["commit"] for t in doc["sections"].values() if t.get("commit")})
    if len(commits) > 1:
        lines[-1] += (
            f" Sections come from more than one run (`--only` merges; commits {', '.join(commits)}): "
            "each states its own commit and load."
        )
    lines += [
        "",
    ]
    for key in SECTIONS:
        t = doc["sections"].get(key)
        if t is None:
            continue
        if "error" in t:
            lines += [f"## {key}", "", f"**failed**: `{t['error']}`", ""]
            continue
        lines += [
            f"## {t['title']}",
            "",
            f"Load average before {t.get('load_before')}, after {t.get('load_after')}"
            + (f"; commit {t['commit']}." if t.get("commit") else "."),
        ]
        if t.get("targets"):
            lines.append("Targets: " + ", ".join(f"{k} = {v}" for k, v in sorted(t["targets"].items())) + ".")
        lines.append("")
        if t["rows"]:
            lines.append("| " + " | ".join(t["columns"]) + " |")
            lines.append("|" + "---|" * len(t["columns"]))
            for r in t["rows"]:
                lines.append("| " + " | ".join(fmt(c).replace("|", "/") for c in r) + " |")
            lines.append("")
        lines += [f"*Notes:* {t['note']}", ""]
        if t.get("figure"):
            rel = os.path.relpath(t["figure"], doc["out_dir"])
            lines += [f"![{t['title']}]({rel})", ""]
        if key == "decision" and t.get("summary", {}).get("verdict"):
            lines += [
                f"**Claim 'the ANN has less computation than the MPC':** {t['summary']['verdict']}.",
                "",
            ]
    lines += export_latency_lines(doc, Path(out_dir or doc["out_dir"]))
    return "\n".join(lines) + "\n"


def export_latency_lines(doc: dict, out_dir: Path) -> list[str]:
    """Table of the exported controller's latency (bench/bench_export.py's bench_export.json)."""
    path = out_dir / "bench_export.json"
    if not path.is_file():
        return []
    ex = json.loads(path.read_text())
    dc = doc.get("decision_cost") or {}
    mpc_c = (dc.get("mpc_c_us") or {}).get("1") or (dc.get("mpc_c_us") or {}).get(1)
    mpc_np = (dc.get("mpc_us") or {}).get("1") or (dc.get("mpc_us") or {}).get(1)
    keys = [
        ("c_float64", "per_call_ns_median", "C float64, per call (timed in a C harness)"),
        ("c_float32", "per_call_ns_median", "C float32, per call"),
        ("ctypes_float64", "per_call_ns_median", "C through ctypes, per call"),
        ("ctypes_float64", "batch_ns_per_decision_median", "C through ctypes, batched"),
        ("onnxruntime_float64", "batch1_ns_median", "onnxruntime float64, batch 1"),
        ("onnxruntime_float64", "batch_ns_per_decision_median", "onnxruntime float64, batched"),
        ("numpy_float64", "per_call_ns_median", "numpy, 1 row"),
        ("numpy_float64", "batch_ns_per_decision_median", "numpy, batched"),
    ]
    nets = ex.get("networks", {})
    names = sorted(nets)
    lines = [
        "## Deployed controller: decision latency (bench/bench_export.py)",
        "",
        f"ns per decision, medians; budget {ex.get('budget_ns', 50000):.0f} ns ({ex.get('budget', '')}); "
        f"load average at the time {ex.get('machine', {}).get('load_avg')}.",
        "",
        "| path | " + " | ".join(f"{n} (h={nets[n].get('hidden')})" for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for sec, field, label in keys:
        cells = [nets[n].get(sec, {}).get(field) for n in names]
        if any(c is not None for c in cells):
            lines.append(f"| {label} | " + " | ".join("" if c is None else f"{c:,.0f}" for c in cells) + " |")
    if mpc_c is not None or mpc_np is not None:
        lines.append(
            "| MPC N = 1 for comparison (C / numpy batch 1, from the decision-cost section) | "
            + " | ".join(
                f"{(mpc_c or float('nan')) * 1e3:,.0f} / {(mpc_np or float('nan')) * 1e3:,.0f}" for _ in names
            )
            + " |"
        )
    lines += [
        "",
        "*What limits it:* in C, the h tanh evaluations; through Python (ctypes per call, onnxruntime "
        "and numpy at batch 1), the interpreter's call overhead, not arithmetic.",
        "",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m bench.run", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke run); pipeline skipped")
    ap.add_argument("--full", action="store_true", help="also time the full-scale `make all`")
    ap.add_argument("--skip-pipeline", action="store_true", help="do not run `make all`")
    ap.add_argument("--only", default="", help=f"comma-separated subset of {','.join(SECTIONS)}")
    ap.add_argument("--repeats", type=int, default=None, help="repeats per measurement (default per section)")
    ap.add_argument(
        "--pipeline-repeats",
        type=int,
        default=3,
        help="fresh `make all` runs per scale in the pipeline section (default 3)",
    )
    ap.add_argument("--threads", type=int, default=1, help="torch/BLAS threads for training (default 1)")
    ap.add_argument(
        "--max-samples", type=int, default=None, help="scaling: largest sample count (default 3M)"
    )
    ap.add_argument("--out", default=str(ROOT / "reports"), help="output folder (default reports/)")
    ap.add_argument(
        "--render",
        action="store_true",
        help="only rewrite bench.md from bench.json and bench_export.json (no measuring)",
    )
    args = ap.parse_args(argv)
    if args.render:
        out_dir = Path(args.out).resolve()
        try:
            doc = json.loads((out_dir / "bench.json").read_text())
        except (OSError, json.JSONDecodeError) as exc:
            print(f"error: --render needs a readable {out_dir / 'bench.json'} ({exc}); run make bench first")
            return 2
        artifact_io.write_text(markdown(doc, out_dir), out_dir / "bench.md")
        print(f"[bench] rewrote {out_dir / 'bench.md'} from {out_dir / 'bench.json'}")
        return 0
    if args.pipeline_repeats < 1:
        ap.error(f"--pipeline-repeats {args.pipeline_repeats}: must be an integer >= 1")
    names = [s.strip() for s in args.only.split(",") if s.strip()] or list(SECTIONS)
    bad = [n for n in names if n not in SECTIONS]
    if bad:
        ap.error(f"unknown {noun(len(bad), 'section')} {bad}; choose from {list(SECTIONS)}")
    out_dir = Path(args.out).resolve()
    json_path = out_dir / "bench.json"
    doc = {"sections": {}}
    if args.only and json_path.is_file():  # a subset updates an existing file
        try:
            doc = json.loads(json_path.read_text())
        except (OSError, json.JSONDecodeError):
            doc = {"sections": {}}
        for t in doc.get("sections", {}).values():  # kept sections keep the commit they were measured at
            if doc.get("commit"):
                t.setdefault("commit", doc["commit"])
    t0 = time.perf_counter()
    start_load = load()
    start_commit = git_commit()  # before anything runs (the tree may change while it measures)
    failed = []
    for name in names:
        print(f"[bench] {name} (load {load()})", flush=True)
        ts = time.perf_counter()
        commit = git_commit()  # the code measured: taken before the section runs its child processes
        try:
            t = run_section(name, args, out_dir)
            check_table(t)
            t["wall_s"] = time.perf_counter() - ts
            t["commit"] = commit  # per section: --only merges sections measured at other commits
        except Exception as exc:  # noqa: BLE001 - one failing section must not lose the others
            traceback.print_exc()
            t = {"key": name, "error": f"{type(exc).__name__}: {exc}"}
            failed.append(name)
        doc["sections"][name] = t
        print(f"[bench] {name} done in {time.perf_counter() - ts:.1f} s", flush=True)
    doc.update(
        {
            "command": "python -m bench.run " + " ".join(argv if argv is not None else sys.argv[1:]),
            "mode": "quick" if args.quick else ("full" if args.full else "default"),
            "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
            "wall_s": time.perf_counter() - t0,
            "load_start": start_load,
            "load_end": load(),
            "environment": environment(),
            "commit": start_commit,
            "out_dir": str(out_dir),
        }
    )
    dec = doc["sections"].get("decision", {})
    if "summary" in dec:
        doc["decision_cost"] = dec["summary"]  # read by the report stage (claim: ANN cheaper than MPC)
    emb = doc["sections"].get("embedded", {})
    if "summary" in emb and "skipped" not in emb["summary"]:
        doc["embedded_cost"] = emb["summary"]  # the same claim on the emulated Cortex-M4
    from boostnet.report.provenance import write_vouched_json

    write_vouched_json(doc, json_path)  # with bench.meta.json, its hash: the report reads it only so
    artifact_io.write_text(markdown(doc), out_dir / "bench.md")
    print(f"[bench] wrote {json_path} and {out_dir / 'bench.md'}" + (f"; failed: {failed}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
