"""Write a network's deployment files and verify them against the numpy reference.

``write_export`` writes, into one folder::

    controller.onnx      float64 ONNX model: x [N, d] (physical units) -> switch [N] int64, score [N]
    controller_f32.onnx  the same in float32 (runtimes without double kernels)
    boostnet_ann.c/.h    C99, double by default, -DBOOSTNET_ANN_FLOAT32 for float

``verify`` runs each of them (onnxruntime; the C code compiled with the system compiler and
called through ctypes, both precisions) on a data set and analyses every disagreement with the
reference (:func:`boostnet.export.reference.analyze`). ``closed_loop_check`` runs the compiled C
controller and a reference controller on scenarios and compares decisions and metrics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import artifact_io
from ..network import as_arrays
from . import c_export, onnx_export
from .ctypes_controller import CompiledANN, CtypesANNController
from .reference import analyze, reference_score

ONNX_FILE = "controller.onnx"
ONNX_F32_FILE = "controller_f32.onnx"
C_FILE = "boostnet_ann.c"
H_FILE = "boostnet_ann.h"
VERIFICATION_FILE = "verification.json"
PRECISIONS = {
    "onnx_float64": "float64",
    "onnx_float32": "float32",
    "c_float64": "float64",
    "c_float32": "float32",
}


def export_files(
    arrays: dict,
    features: list[str],
    *,
    model: str | None = None,
    onnx: bool = True,
    activation: str = "tansig",
) -> dict[str, bytes]:
    """File name -> bytes of every deployment file (deterministic in the weights and features).

    ``onnx=False`` leaves out the ONNX models (the C files need no optional package).
    ``activation``: the C files' hidden activation (:data:`c_export.ACTIVATIONS`); the ONNX
    models keep tanh.
    """
    a = as_arrays(arrays)
    digest = c_export.weights_sha256(a)
    meta = {"weights_sha256": digest, **({"model": model} if model else {})}
    note = f"Model: {model}." if model else ""
    src, hdr = c_export.generate(a, features, source_note=note, activation=activation)
    files = {C_FILE: src.encode(), H_FILE: hdr.encode()}
    if onnx:
        files[ONNX_FILE] = onnx_export.export_bytes(a, features, precision="float64", metadata=meta)
        files[ONNX_F32_FILE] = onnx_export.export_bytes(a, features, precision="float32", metadata=meta)
    return files


def write_export(
    arrays: dict,
    features: list[str],
    out_dir,
    *,
    model: str | None = None,
    onnx: bool = True,
    activation: str = "tansig",
) -> dict[str, str]:
    """Write the files of :func:`export_files` (atomically); returns file name -> sha256."""
    out_dir = Path(out_dir)
    hashes = {}
    files = export_files(arrays, features, model=model, onnx=onnx, activation=activation)
    for name, data in sorted(files.items()):
        artifact_io.write_bytes(data, out_dir / name)
        hashes[name] = artifact_io.file_sha256(out_dir / name)
    return hashes


def _skipped(reason: str) -> dict:
    return {"status": "skipped", "reason": reason}


def verify(
    arrays: dict,
    features: list[str],
    out_dir,
    X,
    *,
    cc: str | None = None,
    max_listed: int = 1000,
    activation: str = "tansig",
) -> dict:
    """Every exported model's decisions on X against the numpy reference (one analysis each).

    ``passed`` is true when no check failed (a compile error fails) and each disagreement (if any)
    sits at the threshold within its precision's rounding; ``complete`` when every check ran (the
    C checks are skipped without a compiler). ``n_disagree`` of the float64 checks is expected to be 0.
    With an approximate C ``activation`` the C checks' bound adds its error
    (:data:`c_export.ACTIVATION_ERROR`): a disagreement must lie within rounding and that error.
    """
    from . import require

    a = as_arrays(arrays)
    out_dir = Path(out_dir)
    X = np.atleast_2d(np.asarray(X, dtype=np.float64))
    ref = reference_score(a, X)
    kw = {"features": features, "max_listed": max_listed, "ref_score": ref}
    checks: dict[str, dict] = {}
    ort = require("onnxruntime")
    for key, fname in (("onnx_float64", ONNX_FILE), ("onnx_float32", ONNX_F32_FILE)):
        sw, sc = onnx_export.OnnxRunner((out_dir / fname).read_bytes()).run(X)
        checks[key] = {"status": "ran", **analyze(a, X, sw, scores=sc, precision=PRECISIONS[key], **kw)}
    info = {"onnxruntime": ort.__version__, "onnx_opset": onnx_export.OPSET}
    cmd = c_export.find_compiler(cc)
    if cmd is None:
        for key in ("c_float64", "c_float32"):
            checks[key] = _skipped(f"no C compiler found ({cc or 'cc'}; set export.cc or $CC)")
    else:
        info["compiler"] = c_export.compiler_version(cmd)
        info["cflags"] = " ".join((*c_export.CFLAGS, *c_export.SHARED_FLAGS))
        for key, f32 in (("c_float64", False), ("c_float32", True)):
            try:
                lib = CompiledANN.build(out_dir, a["W1"].shape[1], float32=f32, cc=cc)
            except c_export.CompileError as exc:
                checks[key] = {"status": "failed", "reason": str(exc)}
                continue
            dec, sc = lib.decide_batch(X), lib.score_batch(X)
            m = min(len(X), 2000)  # the per-call entry points agree with the batch ones
            single = np.array([lib.decide(*row) for row in X[:m]], dtype=np.int64)
            single_sc = np.array([lib.score(*row) for row in X[:m]])
            checks[key] = {
                "status": "ran",
                **analyze(
                    a,
                    X,
                    dec,
                    scores=sc,
                    precision=PRECISIONS[key],
                    activation_error=c_export.ACTIVATION_ERROR[activation],
                    **kw,
                ),
                "per_call_equals_batch": bool(
                    np.array_equal(single, dec[:m]) and np.array_equal(single_sc, sc[:m])
                ),
            }
    ran = [c for c in checks.values() if c["status"] == "ran"]
    passed = all(c["status"] != "failed" for c in checks.values()) and all(
        c["n_disagreements_beyond_rounding"] == 0 and c.get("per_call_equals_batch", True) for c in ran
    )
    return {
        "n_samples": int(X.shape[0]),
        "features": list(features),
        **({} if activation == "tansig" else {"c_activation": activation}),  # the default's bytes unchanged
        "passed": bool(passed),
        "complete": len(ran) == len(checks),
        "checks": checks,
        **info,
    }


def _metric_table(res, b, *, band, steady_window_s, diverge_v):

    m = res.metrics(b, band=band, steady_window_s=steady_window_s, diverge_v=diverge_v)
    return {(int(g), k): float(v) for g, k, v in zip(m["segment"], m["metric"], m["value"])}


def closed_loop_run(ctrl, scenarios, model: dict, *, seed: int = 0, diverge_v: float = 1000.0):
    """One controller's batched run as :func:`closed_loop_check` makes it (divergence recorded)."""
    from ..simulation import simulate

    return simulate(scenarios, ctrl, model, seed=seed, on_diverge="record", diverge_v=diverge_v)


def closed_loop_check(
    reference,
    compiled: CtypesANNController,
    scenarios,
    model: dict,
    *,
    seed: int = 0,
    band: float = 0.02,
    steady_window_s: float = 0.01,
    diverge_v: float = 1000.0,
    reference_run=None,
) -> dict:
    """Both controllers on the same scenarios (one batched run each): decisions and metrics compared.

    reference_run: :func:`closed_loop_run` of ``reference`` with these arguments, when the caller
    has it already (the export stage's float32 check reuses the float64 check's)."""
    if reference_run is None:
        reference_run = closed_loop_run(reference, scenarios, model, seed=seed, diverge_v=diverge_v)
    ra = reference_run
    rb = closed_loop_run(compiled, scenarios, model, seed=seed, diverge_v=diverge_v)
    out = {}
    for b, sc in enumerate(scenarios):
        n = ra.samples(b)
        da, db = ra.decision[:n, b], rb.decision[:n, b]
        diff = np.flatnonzero(~((da == db) | (np.isnan(da) & np.isnan(db))))
        ma = _metric_table(ra, b, band=band, steady_window_s=steady_window_s, diverge_v=diverge_v)
        mb = _metric_table(rb, b, band=band, steady_window_s=steady_window_s, diverge_v=diverge_v)
        keys = sorted(ma)
        va = np.array([ma[k] for k in keys])
        vb = np.array([mb.get(k, np.nan) for k in keys])
        both = np.isfinite(va) & np.isfinite(vb)
        gap = np.where(both, np.abs(va - vb), -1.0)
        j = int(np.argmax(gap)) if keys else 0
        out[sc.name] = {
            "steps": int(n),
            "decisions_equal": bool(diff.size == 0),
            "n_decision_diff": int(diff.size),
            "first_diff_t_s": float(ra.t_s[diff[0]]) if diff.size else None,
            "metrics_equal": bool(set(ma) == set(mb) and np.array_equal(va, vb, equal_nan=True)),
            "max_abs_metric_diff": float(np.max(np.abs(va[both] - vb[both]))) if both.any() else 0.0,
            "largest_metric_diff": (
                {
                    "segment": int(keys[j][0]),
                    "metric": keys[j][1],
                    "reference": float(va[j]),
                    "compiled": float(vb[j]),
                }
                if keys and gap[j] > 0
                else None
            ),
            "diverged": [bool(ra.diverged[b]), bool(rb.diverged[b])],
        }
    return out


def closed_loop_passed(loop: dict, activation: str = "tansig") -> bool:
    """The closed-loop part of ``passed``: with tansig the C network's decisions are the numpy
    network's, step for step, on every scenario. An approximate activation may flip a decision at
    the threshold, after which the two runs part; it must then not diverge where the numpy
    network does not (its metrics beside the reference's are in the record)."""
    if activation == "tansig":
        return all(v["decisions_equal"] for v in loop.values())
    return all(v["diverged"][0] or not v["diverged"][1] for v in loop.values())


def write_verification(report: dict, out_dir) -> Path:
    return artifact_io.write_json(report, Path(out_dir) / VERIFICATION_FILE)
