"""export: each trained network as an ONNX model and a C99 source/header pair, verified.

For each model of ``train.models`` writes into ``export/<model>/``: ``controller.onnx`` (float64),
``controller_f32.onnx``, ``boostnet_ann.c``, ``boostnet_ann.h`` (same weights -> same bytes) and
``verification.json``: onnxruntime's and the compiled C code's decisions (both precisions) against
the numpy reference on ``split/test.parquet``, every disagreement with its distance to the
threshold, and the compiled C controller (float64; float32 for information) against the numpy
ANN controller in closed loop on the scenarios of ``export.closed_loop``. ``passed`` requires the
float64 exports to match the reference in closed loop and every disagreement on the test split to
sit at the threshold within rounding; the command exits with status 1 (after writing everything)
when a model's verification did not pass (a C compile error included). Needs the ``export`` extra
(onnx, onnxruntime). Without a C compiler the C sources are still written, the C checks are
recorded as skipped (``complete: false``) and a warning is printed.
"""

from __future__ import annotations

import sys
from dataclasses import asdict

import numpy as np

import boostnet
from boostnet import artifact_io
from boostnet.errors import CheckFailed, MissingArtifactError
from boostnet.export import require
from boostnet.pipeline import settings
from boostnet.pipeline.lineage import StageRun
from boostnet.pipeline.paths import ROOT, SCENARIO_DIR, data_dir
from boostnet.scenario import load_scenario
from boostnet.text import noun


def run(cfg) -> dict:
    from boostnet.controllers.ann import ANNController
    from boostnet.export import c_export, deploy
    from boostnet.export.ctypes_controller import CtypesANNController

    st = settings.load(cfg)
    seed, plant, models = st.seed, asdict(st.plant), list(st.train.models)
    cc, max_listed, loop_names = st.export.cc, st.export.max_listed, list(st.export.closed_loop)
    act = st.export.activation
    base = data_dir(cfg)
    stage = StageRun(cfg, "export")

    # Every input first: nothing is written unless all of them are there (and current).
    nets = {m: stage.network(f"train/{m}", "train") for m in models}
    test_path = base / "split" / "test.parquet"
    test = stage.parquet("split/test.parquet", "split", artifact_io.SAMPLE_COLUMNS)
    for m, (_, meta) in nets.items():
        for f in meta["features"]:
            if f not in test.columns:
                raise MissingArtifactError(test_path, "split", f"missing column '{f}' (a feature of {m})")
    scenarios = [
        load_scenario(s, SCENARIO_DIR, ROOT, rng=np.random.default_rng(seed), default_vin_v=plant["vin_v"])
        for s in loop_names
    ]
    ev = {
        "band": float(st.evaluate.band),
        "steady_window_s": float(st.evaluate.steady_window_s),
        "diverge_v": float(st.evaluate.diverge_v),
    }
    require("onnx")  # the optional packages last: a missing input names its stage first
    require("onnxruntime")

    with stage:  # every write and the commit: a failure discards the staging
        summary = {}
        for m, (arrays, meta) in nets.items():
            features = list(meta["features"])
            out = stage.out(m)  # staged: C compiled and verified there, committed with the rest
            hashes = deploy.write_export(arrays, features, out, model=m, activation=act)
            X = test[features].to_numpy(dtype=np.float64)
            report = deploy.verify(arrays, features, out, X, cc=cc, max_listed=max_listed, activation=act)
            if scenarios and report["checks"]["c_float64"]["status"] == "ran":
                ref = ANNController(arrays, features, name=f"ann_{m}")
                ctrl = CtypesANNController.from_export(out, features, cc=cc, name=f"ann_{m}_c")
                ref_run = deploy.closed_loop_run(ref, scenarios, plant, seed=seed, diverge_v=ev["diverge_v"])
                loop = deploy.closed_loop_check(
                    ref, ctrl, scenarios, plant, seed=seed, reference_run=ref_run, **ev
                )
                report["closed_loop"] = loop
                report["passed"] = bool(report["passed"] and deploy.closed_loop_passed(loop, act))
                if report["checks"]["c_float32"]["status"] == "ran":  # informative: float32 may differ
                    ctrl32 = CtypesANNController.from_export(
                        out, features, float32=True, cc=cc, name=f"ann_{m}_c32"
                    )
                    report["closed_loop_float32"] = deploy.closed_loop_check(
                        ref, ctrl32, scenarios, plant, seed=seed, reference_run=ref_run, **ev
                    )
            elif scenarios:
                report["closed_loop"] = {"status": "skipped", "reason": "the C code was not compiled"}
            report = {
                "stage": "export",
                "boostnet_version": boostnet.__version__,
                "model": m,
                "hidden": int(arrays["W1"].shape[0]),
                "weights_sha256": c_export.weights_sha256(arrays),
                "test_split": "split/test.parquet",
                "files": hashes,
                **report,
            }
            deploy.write_verification(report, out)
            summary[m] = report
            n = {
                k: (str(v["n_disagree"]) if v["status"] == "ran" else v["status"])
                for k, v in report["checks"].items()
            }
            loop_txt = ""
            if isinstance(report.get("closed_loop"), dict) and "status" not in report["closed_loop"]:
                same = sum(
                    v["decisions_equal"] and v["metrics_equal"] for v in report["closed_loop"].values()
                )
                loop_txt = (
                    f", closed loop identical on {same}/{len(scenarios)} {noun(len(scenarios), 'scenario')}"
                )
                if "closed_loop_float32" in report:
                    same32 = sum(v["decisions_equal"] for v in report["closed_loop_float32"].values())
                    loop_txt += f" (f32 {same32}/{len(scenarios)})"
            print(
                f"export {m}: {len(X)} test samples, disagreements onnx {n['onnx_float64']} "
                f"(f32 {n['onnx_float32']}), C {n['c_float64']} (f32 {n['c_float32']}){loop_txt}"
                f"{'' if report['passed'] else ' - NOT PASSED, see verification.json'} -> {base / 'export' / m}"
            )
            if not report["complete"]:
                print(
                    f"warning: export {m}: C checks skipped (no C compiler; set export.cc or $CC)",
                    file=sys.stderr,
                )

        stage.commit({"passed": {m: r["passed"] for m, r in summary.items()}})
    failed = [m for m, r in summary.items() if not r["passed"]]
    if failed:  # the files are written (verification.json is the evidence), but make must notice
        raise CheckFailed(
            f"export verification did not pass for {', '.join(failed)}: see "
            f"{base / 'export'}/<model>/verification.json"
        )
    return summary
