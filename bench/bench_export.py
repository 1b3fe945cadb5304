"""Decision latency of the exported controller: C (timed inside C), ctypes, onnxruntime, numpy.

Usage (from the repository root):
    .venv/bin/python bench/bench_export.py [--out reports/bench_export.json] [--data-dir data]
                                           [--hidden 15] [--reps 30]

Networks: the trained ones under <data-dir>/train/<model>/ where they exist, else the hand-built
current-reference-law network of boostnet.export.synthetic with --hidden units. Inputs: the rows
of <data-dir>/split/test.parquet where it exists, else synthetic states shaped like it. For each network:

- C (float64 and -DBOOSTNET_ANN_FLOAT32): a small harness compiled from a C main with the export's
  strict flags times ``boostnet_ann_decide`` per call (separate translation unit, so a real call)
  and ``boostnet_ann_decide_batch`` over all inputs, with clock_gettime; best and median of --reps.
- ctypes: one ``decide`` call from Python (per call), ``decide_batch`` over all inputs.
- onnxruntime (one thread): batch 1 (one session.run per decision) and one run over all inputs.
- numpy: the project's forward pass + threshold on one row (what ANNController costs per
  scenario-period at batch 1) and on all inputs.
All figures are ns per decision; the budget is one switching period (50 us at 20 kHz). Writes a
JSON fragment for the benchmark table. Not run by the tests.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np

import boostnet
from boostnet import artifact_io
from boostnet.export import c_export, deploy, synthetic
from boostnet.export.ctypes_controller import CompiledANN
from boostnet.network import decide, load_network

ROOT = Path(__file__).resolve().parents[1]
BUDGET_NS = 50_000.0  # one period at fs = 20 kHz

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "boostnet_ann.h"

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    long n, reps, r, k;
    double *v, *c, *i, *single, *batch;
    int *out;
    volatile long sink = 0;
    FILE *f;
    if (argc != 4) return 2;
    n = atol(argv[2]);
    reps = atol(argv[3]);
    v = malloc(sizeof(double) * (size_t)n); c = malloc(sizeof(double) * (size_t)n);
    i = malloc(sizeof(double) * (size_t)n); out = malloc(sizeof(int) * (size_t)n);
    single = malloc(sizeof(double) * (size_t)reps); batch = malloc(sizeof(double) * (size_t)reps);
    f = fopen(argv[1], "rb");
    if (!f || fread(v, sizeof(double), (size_t)n, f) != (size_t)n || fread(c, sizeof(double), (size_t)n, f) != (size_t)n
        || fread(i, sizeof(double), (size_t)n, f) != (size_t)n) return 3;
    fclose(f);
    for (r = -2; r < reps; ++r) {  /* two warm-up rounds */
        double t0 = now_ns(), t1;
        long acc = 0;
        for (k = 0; k < n; ++k) acc += boostnet_ann_decide(v[k], c[k], i[k]);
        t1 = now_ns();
        sink += acc;
        if (r >= 0) single[r] = (t1 - t0) / (double)n;
        t0 = now_ns();
        boostnet_ann_decide_batch(v, c, i, out, (int)n);
        t1 = now_ns();
        sink += out[n - 1];
        if (r >= 0) batch[r] = (t1 - t0) / (double)n;
    }
    qsort(single, (size_t)reps, sizeof(double), cmp);
    qsort(batch, (size_t)reps, sizeof(double), cmp);
    printf("{\"per_call_ns_best\": %.3f, \"per_call_ns_median\": %.3f, "
           "\"batch_ns_per_decision_best\": %.3f, \"batch_ns_per_decision_median\": %.3f, \"checksum\": %ld}\n",
           single[0], single[reps / 2], batch[0], batch[reps / 2], (long)sink);
    return 0;
}
"""


def networks(data_dir: Path, hidden: int) -> dict[str, tuple[dict, list[str], str]]:
    nets = {}
    for m in ("br", "mlp"):
        d = data_dir / "train" / m
        if (d / "model.json").is_file():
            arrays, meta = load_network(d, stage="train")
            nets[m] = (arrays, list(meta["features"]), f"train/{m}")
    if not nets:
        nets["synthetic"] = (
            synthetic.law_network(hidden),
            list(synthetic.FEATURES),
            f"boostnet.export.synthetic.law_network({hidden})",
        )
    return nets


def inputs(data_dir: Path, features: list[str], n_max: int) -> tuple[np.ndarray, str]:
    p = data_dir / "split" / "test.parquet"
    if p.is_file():
        df = artifact_io.read_parquet(p, "split")
        if all(f in df.columns for f in features):
            return df[features].to_numpy(dtype=np.float64)[:n_max], "split/test.parquet"
    return synthetic.uniform_samples(n_max, seed=0)[features].to_numpy(), "synthetic.uniform_samples"


def per_call_ns(fn, args: list, reps: int) -> dict:
    """Median and best over ``reps`` blocks of one call per row of ``args``."""
    fn(*args[0])
    times = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        for a in args:
            fn(*a)
        times.append((time.perf_counter_ns() - t0) / len(args))
    return {"per_call_ns_best": float(np.min(times)), "per_call_ns_median": float(np.median(times))}


def batch_ns(fn, n: int, reps: int) -> dict:
    fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        times.append((time.perf_counter_ns() - t0) / n)
    return {
        "batch_ns_per_decision_best": float(np.min(times)),
        "batch_ns_per_decision_median": float(np.median(times)),
        "batch": n,
    }


def bench_c(out_dir: Path, X: np.ndarray, reps: int, float32: bool) -> dict:
    data = out_dir / "inputs.bin"
    data.write_bytes(np.ascontiguousarray(X.T, dtype="<f8").tobytes())  # column-major: vref, vc, il
    main = out_dir / "harness.c"
    main.write_text(HARNESS)
    exe = out_dir / ("harness_f32" if float32 else "harness")
    cmd = c_export.compile_c(
        [main, out_dir / deploy.C_FILE],
        exe,
        shared=False,
        float32=False,
        extra=[f"-I{out_dir}", *(["-DBOOSTNET_ANN_FLOAT32"] if float32 else [])],
    )
    r = subprocess.run(
        [str(exe), str(data), str(len(X)), str(reps)], check=True, capture_output=True, text=True
    )
    res = json.loads(r.stdout)
    res.pop("checksum")
    res["command"] = " ".join(cmd[:-3] + ["harness.c", deploy.C_FILE, "-lm"]).replace(str(out_dir), ".")
    return res


def bench_onnx(runner, X: np.ndarray, rows: list, reps: int) -> dict:
    sess, dt = runner.session, runner.dtype
    one = [(np.asarray([r], dtype=dt),) for r in rows]
    big = np.ascontiguousarray(X, dtype=dt)
    single = per_call_ns(lambda x: sess.run(None, {"x": x}), one, reps)
    return {
        **{k.replace("per_call", "batch1"): v for k, v in single.items()},
        **batch_ns(lambda: sess.run(None, {"x": big}), len(X), reps),
    }


def bench_network(arrays: dict, features: list[str], X: np.ndarray, reps: int, calls: int) -> dict:
    res: dict = {"hidden": int(np.shape(arrays["W1"])[0]), "n_inputs": int(X.shape[0])}
    rows = [tuple(map(float, r)) for r in X[:calls]]
    with tempfile.TemporaryDirectory(prefix="bench_export_") as tmp:
        tmp = Path(tmp)
        deploy.write_export(arrays, features, tmp)
        have_cc = c_export.find_compiler() is not None
        if have_cc and features == synthetic.FEATURES:
            res["c_float64"] = bench_c(tmp, X, reps, float32=False)
            res["c_float32"] = bench_c(tmp, X, reps, float32=True)
        if have_cc:
            lib = CompiledANN.build(tmp, len(features))
            cols = [np.ascontiguousarray(X[:, j]) for j in range(X.shape[1])]
            out = np.empty(len(X), dtype=np.intc)
            res["ctypes_float64"] = {
                **per_call_ns(lib.decide, rows, reps),
                **batch_ns(lambda: lib.decide_columns(cols, out), len(X), reps),
            }
        else:  # no C compiler: the Python paths below are still timed
            res["ctypes_float64"] = {"status": "skipped", "reason": "no C compiler ($CC or cc)"}
        try:
            from boostnet.export.onnx_export import OnnxRunner

            for prec, fname in (("float64", deploy.ONNX_FILE), ("float32", deploy.ONNX_F32_FILE)):
                res[f"onnxruntime_{prec}"] = bench_onnx(
                    OnnxRunner((tmp / fname).read_bytes(), threads=1), X, rows, reps
                )
        except Exception as exc:  # noqa: BLE001 - onnxruntime missing: recorded, not fatal
            res["onnxruntime"] = {"status": "skipped", "reason": f"{type(exc).__name__}: {exc}"}
    a = {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}
    one_rows = [(np.asarray([r]),) for r in rows]
    res["numpy_float64"] = {
        **per_call_ns(lambda x: decide(a, x), one_rows, reps),
        **batch_ns(lambda: decide(a, X), len(X), reps),
    }
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "bench_export.json"))
    ap.add_argument("--data-dir", default=str(ROOT / "data"), help="where train/ and split/ are")
    ap.add_argument("--hidden", type=int, default=15, help="hidden units of the synthetic network")
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--calls", type=int, default=2000, help="rows for the per-call (Python) timings")
    ap.add_argument("--n", type=int, default=20000, help="at most this many input rows")
    args = ap.parse_args()
    report = {
        "bench": "export",
        "boostnet_version": boostnet.__version__,
        "unit": "ns per decision",
        "budget_ns": BUDGET_NS,
        "budget": "one switching period at 20 kHz",
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "load_avg": [round(x, 2) for x in os.getloadavg()],
            "python": platform.python_version(),
            "numpy": np.__version__,
        },
        "networks": {},
    }
    cmd = c_export.find_compiler()
    if cmd is not None:
        report["machine"]["compiler"] = c_export.compiler_version(cmd)
    try:
        import onnxruntime

        report["machine"]["onnxruntime"] = onnxruntime.__version__
    except ModuleNotFoundError:
        pass
    data_dir = Path(args.data_dir)
    for name, (arrays, features, source) in networks(data_dir, args.hidden).items():
        X, xsrc = inputs(data_dir, features, args.n)
        r = bench_network(arrays, features, X, args.reps, min(args.calls, len(X)))
        report["networks"][name] = {"source": source, "inputs": xsrc, **r}
        c64 = r.get("c_float64", {}).get("per_call_ns_median", float("nan"))
        o1 = r.get("onnxruntime_float64", {}).get("batch1_ns_median", float("nan"))
        ct = r["ctypes_float64"].get("per_call_ns_median", float("nan"))
        print(
            f"{name} (3-{r['hidden']}-1): C {c64:.1f} ns/decision, ctypes "
            f"{ct:.0f} ns, onnxruntime batch 1 {o1:.0f} ns, "
            f"numpy 1 row {r['numpy_float64']['per_call_ns_median']:.0f} ns (budget {BUDGET_NS:.0f} ns)"
        )
    artifact_io.write_json(report, args.out)
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
