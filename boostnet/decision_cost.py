"""The cost of one control decision: the expert MPC against the network that imitates it.

Two measures, both per decision:

* **operations** (analytic, deterministic): add, multiply, compare/select = 1 op; each tanh is
  charged :data:`W_TANH` ops. The enumeration MPC (``boostnet.controllers.mpc``) expands each
  predicted state into its two successors, :func:`mpc_expansion` ops per expansion (28 for the
  current-reference cost with a constant bias), 2^N - 1 expansions and 2^N - 1 compares of the
  argmin: ``(per + 1) (2^N - 1)`` ops. The network d -> h -> 1 (``boostnet.network``): input scaling
  3d, hidden affine 2dh, h tanh, output 2h, output scaling 2, threshold 1.
* **time** in C compiled here (``cc -O2``, no ``-ffast-math``, libm tanh): the same algorithms,
  scalar, one decision after the other; what a microcontroller pays is closer to this than to the
  numpy controllers' time, which is interpreter overhead. The C decisions are checked against the
  project's controllers on the same states (:func:`measure`'s ``agreement``).

Used by the ``cost`` stage (``boostnet.pipeline.cost``, part of ``make all``) and the benchmarks
(``bench.bench_decision``, ``bench.expert_cost``, ``bench.bench_embedded``: the C source is theirs
too).
"""

from __future__ import annotations

import ctypes
import math
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

W_TANH = 10  # ops charged per tanh in the headline count (1 and 20 reported too)
C_FEATURES = ["vref_v", "vc_v", "il_a"]  # the inputs of the C network, in this order

MPC_EXPANSION = {
    "i_on": 3,
    "v_on": 1,
    "i_off,v_off": 10,
    "diode clamp": 3,
    "i_ref": 5,
    "stage costs": 4,
    "accumulate": 2,
}


def mpc_expansion(cost: str = "current_reference", load_feedforward: bool = False) -> dict:
    """Ops of one expansion of a predicted state into its two successors, by part.

    ``current_reference``: i_ref = clip(K (Vref - v) + b, 0, Imax) (5 ops; the feed-forward bias
    v^2 g / Vin adds 3), two costs (i_ref - i)^2; ``paper_literal``: no reference, two costs
    (Vref - v)^2."""
    out = dict(MPC_EXPANSION)
    if cost == "paper_literal":
        out["i_ref"] = 0
    elif load_feedforward:
        out["i_ref"] += 3
    return out


def mpc_ops(horizon: int, cost: str = "current_reference", load_feedforward: bool = False) -> int:
    per = sum(mpc_expansion(cost, load_feedforward).values())  # 28 by default
    return (per + 1) * (2**horizon - 1)  # + one argmin compare per extra sequence


def ann_ops(hidden: int, d: int = 3, w_tanh: float = W_TANH) -> float:
    """Arithmetic ops of one ANN decision, with each tanh counted as ``w_tanh`` ops."""
    return 3 * d + 2 * d * hidden + 2 * hidden + 2 + 1 + w_tanh * hidden


def crossover(mpc: dict, ann: float):
    """The smallest horizon at which the MPC costs more than the ANN (None if none up to max N)."""
    for n in sorted(mpc):
        if mpc[n] is not None and mpc[n] > ann:
            return n
    return None


# ---------------------------------------------------------------------------------------------
# C, compiled here
# ---------------------------------------------------------------------------------------------
C_SOURCE = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <time.h>
#ifndef MAXS
#define MAXS 512 /* 2^(N-1) parents at the last step: N <= 10 */
#endif
/* m: a_i, b_i, a_v, p11, p12, p21, p22, e1, e2 (one-period maps); breadth-first as the numpy MPC.
   cost 0: current reference (bias b, or v^2 g / vin with ff), cost 1: eq. (6) as printed. */
static int mpc_core(const double *m, double vin, double v, double i, double vref, int N,
                    double K, double b, double imax, int cost, int ff, double g) {
    static double I[2][2 * MAXS], V[2][2 * MAXS], C[2][2 * MAXS];
    int cur = 0, M = 1;
    I[0][0] = i; V[0][0] = v; C[0][0] = 0.0;
    for (int s = 0; s < N; s++) {
        int nx = 1 - cur;
        for (int p = 0; p < M; p++) {
            double ii = I[cur][p], vv = V[cur][p], cc = C[cur][p];
            double i_on = m[0] * ii + vin * m[1], v_on = m[2] * vv;
            double i_off = m[3] * ii + m[4] * vv + vin * m[7], v_off = m[5] * ii + m[6] * vv + vin * m[8];
            if (i_off < 0.0) { i_off = 0.0; v_off = v_on; }
            double d0, d1;
            if (cost == 0) {
                double ir = K * (vref - vv) + (ff ? vv * vv * g / vin : b);
                ir = ir < 0.0 ? 0.0 : (ir > imax ? imax : ir);
                d0 = ir - i_off; d1 = ir - i_on;
            } else {
                d0 = vref - v_off; d1 = vref - v_on;
            }
            I[nx][p] = i_off; V[nx][p] = v_off; C[nx][p] = cc + d0 * d0;
            I[nx][p + M] = i_on; V[nx][p + M] = v_on; C[nx][p + M] = cc + d1 * d1;
        }
        M *= 2; cur = nx;
    }
    int best = 0; double bc = C[cur][0];
    for (int k = 1; k < M; k++) if (C[cur][k] < bc) { bc = C[cur][k]; best = k; }
    return best & 1;
}

int mpc_decide(const double *m, double vin, double v, double i, double vref, int N,
               double K, double b, double imax) {
    return mpc_core(m, vin, v, i, vref, N, K, b, imax, 0, 0, 0.0);
}

int ann_decide(const double *W1, const double *b1, const double *W2, double b2, const double *xmin,
               const double *gain, double yg, double yo, double thr, int h, double vref, double v, double i) {
    double x0 = (vref - xmin[0]) * gain[0] - 1.0, x1 = (v - xmin[1]) * gain[1] - 1.0,
           x2 = (i - xmin[2]) * gain[2] - 1.0, z = b2;
    for (int j = 0; j < h; j++)
        z += W2[j] * tanh(W1[3 * j] * x0 + W1[3 * j + 1] * x1 + W1[3 * j + 2] * x2 + b1[j]);
    return z * yg + yo >= thr;
}

static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }

/* seconds per decision over reps x n calls; *sink gets the number of ON decisions */
double time_mpc(const double *m, double vin, const double *v, const double *i, const double *vref, int n,
                int reps, int N, double K, double b, double imax, long *sink) {
    long s = 0; double t0 = now();
    for (int r = 0; r < reps; r++) for (int k = 0; k < n; k++) s += mpc_decide(m, vin, v[k], i[k], vref[k], N, K, b, imax);
    double dt = now() - t0; *sink = s; return dt / ((double)reps * n);
}

/* each state k with its own maps m[9k..9k+8], input voltage vin[k] and load conductance g[k] */
void mpc_decide_states(const double *m, const double *vin, const double *g, const double *v, const double *i,
                       const double *vref, int n, int N, double K, double b, double imax, int cost, int ff,
                       int *out) {
    for (int k = 0; k < n; k++) out[k] = mpc_core(m + 9 * k, vin[k], v[k], i[k], vref[k], N, K, b, imax, cost, ff, g[k]);
}

double time_mpc_states(const double *m, const double *vin, const double *g, const double *v, const double *i,
                       const double *vref, int n, int reps, int N, double K, double b, double imax, int cost,
                       int ff, long *sink) {
    long s = 0; double t0 = now();
    for (int r = 0; r < reps; r++) for (int k = 0; k < n; k++)
        s += mpc_core(m + 9 * k, vin[k], v[k], i[k], vref[k], N, K, b, imax, cost, ff, g[k]);
    double dt = now() - t0; *sink = s; return dt / ((double)reps * n);
}

double time_ann(const double *W1, const double *b1, const double *W2, double b2, const double *xmin,
                const double *gain, double yg, double yo, double thr, int h, const double *v, const double *i,
                const double *vref, int n, int reps, long *sink) {
    long s = 0; double t0 = now();
    for (int r = 0; r < reps; r++) for (int k = 0; k < n; k++)
        s += ann_decide(W1, b1, W2, b2, xmin, gain, yg, yo, thr, h, vref[k], v[k], i[k]);
    double dt = now() - t0; *sink = s; return dt / ((double)reps * n);
}
"""
C_FLAGS = ["-O2", "-std=c99", "-shared", "-fPIC"]
MAX_HORIZON_C = 10  # MAXS = 512
_D = ctypes.c_double
_I = ctypes.c_int
_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)
_LP = ctypes.POINTER(ctypes.c_long)


class CLib:
    def __init__(self, path: Path, tmp):
        self._tmp = tmp
        self.lib = ctypes.CDLL(str(path))
        L = self.lib
        L.mpc_decide.argtypes = [_DP, _D, _D, _D, _D, _I, _D, _D, _D]
        L.mpc_decide.restype = _I
        L.ann_decide.argtypes = [_DP, _DP, _DP, _D, _DP, _DP, _D, _D, _D, _I, _D, _D, _D]
        L.ann_decide.restype = _I
        L.time_mpc.argtypes = [_DP, _D, _DP, _DP, _DP, _I, _I, _I, _D, _D, _D, _LP]
        L.time_mpc.restype = _D
        states = [_DP, _DP, _DP, _DP, _DP, _DP, _I]
        L.mpc_decide_states.argtypes = [*states, _I, _D, _D, _D, _I, _I, _IP]
        L.mpc_decide_states.restype = None
        L.time_mpc_states.argtypes = [*states, _I, _I, _D, _D, _D, _I, _I, _LP]
        L.time_mpc_states.restype = _D
        L.time_ann.argtypes = [_DP, _DP, _DP, _D, _DP, _DP, _D, _D, _D, _I, _DP, _DP, _DP, _I, _I, _LP]
        L.time_ann.restype = _D

    @staticmethod
    def ptr(a: np.ndarray):
        return a.ctypes.data_as(_DP)


def compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def build_c() -> tuple[CLib | None, str]:
    """(the compiled library, a line naming the compiler), or (None, why not)."""
    cc = compiler()
    if cc is None:
        return None, "no C compiler"
    tmp = tempfile.TemporaryDirectory(prefix="boostnet_decide_")
    src, lib = Path(tmp.name) / "decide.c", Path(tmp.name) / "libdecide.so"
    src.write_text(C_SOURCE)
    proc = subprocess.run([cc, *C_FLAGS, "-o", str(lib), str(src), "-lm"], capture_output=True, text=True)
    if proc.returncode != 0:
        return None, f"compile failed: {proc.stderr.strip()[:200]}"
    ver = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[:1]
    return CLib(lib, tmp), f"{Path(cc).name} {' '.join(C_FLAGS[:2])} ({ver[0] if ver else '?'})"


def _gain(a):
    rng = a["x_max"] - a["x_min"]
    return np.where(rng > 0, 2.0 / np.where(rng > 0, rng, 1.0), 1.0)


def c_ann_args(a: dict):
    """(the arguments of ``ann_decide`` / ``time_ann`` before the states, the arrays they point into:
    keep them alive while the arguments are used)."""
    keep = [
        np.ascontiguousarray(a["W1"], dtype=np.float64).ravel(),
        np.ascontiguousarray(a["b1"], dtype=np.float64),
        np.ascontiguousarray(a["W2"], dtype=np.float64).ravel(),
        np.ascontiguousarray(a["x_min"], dtype=np.float64),
        np.ascontiguousarray(_gain(a), dtype=np.float64),
    ]
    p = CLib.ptr
    args = (
        p(keep[0]),
        p(keep[1]),
        p(keep[2]),
        float(a["b2"]),
        p(keep[3]),
        p(keep[4]),
        float(a["y_gain"]),
        float(a["y_offset"]),
        float(a["threshold"]),
        int(a["W1"].shape[0]),
    )
    return args, keep


# ---------------------------------------------------------------------------------------------
# The measurement of the cost stage
# ---------------------------------------------------------------------------------------------
REPEATS = 9  # interleaved samples per implementation: median, quartiles, min-max
OPS_PER_SAMPLE = 2e7  # each sample runs about this many operations (a few ms)


def machine() -> dict:
    """What the times were measured on: CPU model, cores, the load averages (other work inflates them)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover - not on Linux
        load = None
    return {"cpu": cpu, "cores": os.cpu_count(), "system": platform.system(), "load_before": load}


def spread(samples_s, unit_scale: float = 1e9) -> dict:
    """Median, quartiles (the spread a comparison allows for: a sample slowed by other work moves
    them little), min, max and the samples themselves, in ns."""
    a = np.asarray(samples_s, dtype=np.float64) * unit_scale
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    return {
        "median": float(med),
        "q1": float(q1),
        "q3": float(q3),
        "min": float(a.min()),
        "max": float(a.max()),
        "samples": [float(x) for x in a],
    }


def _context(plant: dict, load_ohm: np.ndarray, vin_v: np.ndarray):
    from boostnet.controllers.base import ControlContext
    from boostnet.plant import PlantParams

    b = load_ohm.size
    p = PlantParams.broadcast(b, plant["l_h"], plant["c_f"], plant["rl_ohm"])
    g = np.where(np.isfinite(load_ohm), 1.0 / load_ohm, 0.0)
    return ControlContext.at(p, g, vin_v, 1.0 / float(plant["fs_hz"])), g


def expert_ops(expert_cfg: dict) -> dict | None:
    """The enumeration MPC's analytic ops at its horizon (None for a cost this count does not cover)."""
    cost = expert_cfg.get("cost")
    if cost not in ("current_reference", "paper_literal"):
        return None
    n, ff = int(expert_cfg.get("horizon", 1)), bool(expert_cfg.get("load_feedforward", False))
    return {
        "ops": mpc_ops(n, cost, ff),
        "ops_per_expansion": mpc_expansion(cost, ff),
        "ops_by_horizon": {str(k): mpc_ops(k, cost, ff) for k in range(1, 11)},
    }


def measure(expert_cfg: dict, plant: dict, states, networks: dict, repeats: int = REPEATS) -> dict:
    """The decision cost of the expert and each network on ``states`` (columns vref_v, vc_v, il_a,
    load_ohm, vin_v): operations and the C decisions' agreement with the project's controllers
    (deterministic), and under ``decision_time`` the C times of this machine (measured: they differ
    by run; lineage masks the key). ``networks``: {model: (arrays, model meta, weights sha256)}."""
    from boostnet.controllers import MPC, make_expert
    from boostnet.network import decide

    vc, il, vref, load, vin = (
        np.ascontiguousarray(states[c].to_numpy(np.float64))
        for c in ("vc_v", "il_a", "vref_v", "load_ohm", "vin_v")
    )
    n = int(vc.size)
    ops = expert_ops(expert_cfg)
    out: dict = {
        "about": (
            "decision cost per decision: analytic operations (add, mul, compare/select = 1; tanh = "
            f"{W_TANH} ops) and C -O2 time on this machine (decision_time: median, quartiles and min-max "
            f"of {repeats} interleaved samples, ns)"
        ),
        "states": {"source": "split/test.parquet", "n": n},
        "expert": {
            "config": {k: v for k, v in expert_cfg.items() if v is not None},
            "horizon": int(expert_cfg.get("horizon", 1)),
        },
        "networks": {},
    }
    if ops is None:
        out["expert"]["measured"] = False
        out["expert"]["why"] = (
            f"expert.cost={expert_cfg.get('cost')}: not the enumeration MPC; make long measures the long-horizon "
            "expert (python -m bench.expert_cost -> decision_cost.json)"
        )
    else:
        out["expert"].update(measured=True, sequences=2 ** out["expert"]["horizon"], **ops)
    for model, (arrays, meta, sha) in sorted(networks.items()):
        h, feats = int(arrays["W1"].shape[0]), list(meta.get("features") or [])
        net = {
            "hidden": h,
            "features": feats,
            "weights_sha256": sha,
            "ops": ann_ops(h, len(feats)),
            "tanh": h,
            "w_tanh": W_TANH,
            "ops_by_tanh_weight": {str(w): ann_ops(h, len(feats), w) for w in (1, 10, 20)},
            "in_c": feats == C_FEATURES,
        }
        if ops is not None:
            net["crossover_horizon_ops"] = crossover(
                {int(k): v for k, v in ops["ops_by_horizon"].items()}, net["ops"]
            )
        out["networks"][model] = net

    lib, cinfo = build_c()
    timing: dict = {"compiler": cinfo, "machine": machine(), "repeats": repeats, "ns_per_decision": {}}
    out["decision_time"] = timing
    if lib is None or n == 0:
        timing["error"] = cinfo if lib is None else "no states"
        return out
    agreement: dict = {}
    out["agreement"] = agreement
    run_mpc = ops is not None and out["expert"]["horizon"] <= MAX_HORIZON_C
    sink = ctypes.c_long()
    jobs = {}  # name -> (a function of the repeat count returning seconds per decision, ops per decision)
    if run_mpc:
        expert = make_expert(expert_cfg)
        assert isinstance(expert, MPC)
        ctx, g = _context(plant, load, vin)
        mp = ctx.maps
        M = np.ascontiguousarray(
            np.column_stack(
                [
                    np.broadcast_to(np.asarray(c, np.float64), (n,))
                    for c in (mp.on_ai, mp.on_bi, mp.on_av, *mp.off)
                ]
            )
        )
        g = np.ascontiguousarray(g, dtype=np.float64)
        law = (
            int(expert.horizon),
            expert.k_a_per_v,
            expert.i_bias_a,
            expert.i_max_a,
            0 if expert.cost == "current_reference" else 1,
            int(expert.load_feedforward),
        )
        ref = expert.decide(vc, il, vref, ctx).astype(np.int32)
        got = np.zeros(n, dtype=np.int32)
        p = CLib.ptr
        lib.lib.mpc_decide_states(p(M), p(vin), p(g), p(vc), p(il), p(vref), n, *law, got.ctypes.data_as(_IP))
        agreement["mpc"] = float(np.mean(got == ref))

        def t_mpc(reps):
            return lib.lib.time_mpc_states(
                p(M), p(vin), p(g), p(vc), p(il), p(vref), n, reps, *law, ctypes.byref(sink)
            )

        jobs["mpc"] = (t_mpc, ops["ops"])
    keep_alive = []
    for model, (arrays, _meta, _) in sorted(networks.items()):
        if not out["networks"][model]["in_c"]:
            continue
        args, keep = c_ann_args(arrays)
        keep_alive.append(keep)
        X = np.column_stack([vref, vc, il])
        ref = decide(arrays, X).astype(np.int64)
        got = np.array([lib.lib.ann_decide(*args, vref[k], vc[k], il[k]) for k in range(n)], dtype=np.int64)
        agreement[model] = float(np.mean(got == ref))

        def t_ann(reps, args=args):
            return lib.lib.time_ann(
                *args, CLib.ptr(vc), CLib.ptr(il), CLib.ptr(vref), n, reps, ctypes.byref(sink)
            )

        jobs[model] = (t_ann, out["networks"][model]["ops"])
    reps = {k: max(1, math.ceil(OPS_PER_SAMPLE / max(o, 1.0) / n)) for k, (_, o) in jobs.items()}
    samples: dict = {k: [] for k in jobs}
    for k, (fn, _) in jobs.items():  # one warm-up each (caches, the CPU's clock)
        fn(reps[k])
    t0 = time.perf_counter()
    for _ in range(repeats):  # interleaved: a slow moment of the machine hits every implementation
        for k, (fn, _) in jobs.items():
            samples[k].append(fn(reps[k]))
    timing["wall_time_s"] = time.perf_counter() - t0
    timing["decisions_per_sample"] = {k: reps[k] * n for k in jobs}
    timing["ns_per_decision"] = {k: spread(v) for k, v in samples.items()}
    try:
        timing["machine"]["load_after"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        pass
    return out
