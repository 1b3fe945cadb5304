"""The export: ONNX and C99 deployments of a network agree with the numpy reference.

Every test builds its own small network (boostnet.export.synthetic, the current-reference law as a
3-4-1 tanh net) and data in tmp dirs; nothing here reads data/.
"""

import importlib
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from boostnet import artifact_io
from boostnet.controllers.ann import ANNController
from boostnet.export import c_export, deploy, reference, stage, synthetic
from boostnet.export.ctypes_controller import CompiledANN, CtypesANNController
from boostnet.network import forward, save_network
from boostnet.pipeline.lineage import adopt
from boostnet.scenario import load_scenario, parse_scenario

from .conftest import PAPER, SCENARIO_DIR
from .stagehelp import files_under, make_cfg, run_stage

FEATS = synthetic.FEATURES
needs_cc = pytest.mark.skipif(c_export.find_compiler() is None, reason="no C compiler (cc)")
SHORT = {
    "name": "short_step",
    "duration_s": 0.15,
    "vref_v": [[0.0, 95.0]],
    "load_ohm": [[0.0, 20.0], [0.1, 10.0]],
    "initial": {"vc_v": 70.0, "il_a": 0.0},
}


def _importable(name: str) -> bool:
    try:
        importlib.import_module(name)
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def net():
    return synthetic.law_network(4, seed=1)


@pytest.fixture(scope="module")
def parts(net):
    """Uniform states, states on the decision boundary, a closed-loop trajectory (like the test split)."""
    from boostnet.simulation import simulate

    res = simulate([parse_scenario(SHORT)], ANNController(net, FEATS), PAPER)
    return {
        "uniform": synthetic.uniform_samples(3000, seed=2)[FEATS].to_numpy(),
        "boundary": synthetic.boundary_samples(net, 2000, seed=3),
        "trajectory": np.column_stack([res.vref_v[:, 0], res.vc_v[:, 0], res.il_a[:, 0]]),
    }


@pytest.fixture(scope="module")
def data(parts):
    return np.vstack(list(parts.values()))


@pytest.fixture(scope="module")
def on_boundary(parts):
    """Rows within float64 ulps of the threshold, where even a float64 export may flip."""
    return np.concatenate([np.full(len(v), k == "boundary") for k, v in parts.items()])


@pytest.fixture(scope="module")
def exported(net, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    deploy.write_export(net, FEATS, out, model="br", onnx=_importable("onnx"))
    return out


# ---------------------------------------------------------------------------------------------
# reference, bound, analysis
# ---------------------------------------------------------------------------------------------
def test_reference_is_the_project_forward(net, data):
    assert np.array_equal(reference.reference_score(net, data), forward(net, data))
    assert np.allclose(reference.score_numpy(net, data), forward(net, data), rtol=0, atol=1e-12)


@pytest.mark.parametrize("precision,dtype", [("float32", np.float32), ("float64", np.float64)])
def test_rounding_bound_covers_numpy_in_that_precision(net, data, precision, dtype):
    err = np.abs(reference.score_numpy(net, data, dtype=dtype) - forward(net, data))
    bound = reference.rounding_bound(net, data, precision) + reference.rounding_bound(net, data, "float64")
    assert np.all(err <= bound)
    assert bound.max() < (1e-3 if precision == "float32" else 1e-11)  # a bound, but not a useless one


def test_analyze_flags_flips_beyond_rounding_and_explains_those_at_threshold(net, data):
    ref = reference.reference_decision(net, data)
    margin = np.abs(reference.reference_score(net, data) - 0.5)
    far, near = int(np.argmax(margin)), int(np.argmin(margin))
    dec = ref.copy()
    dec[[far, near]] ^= 1
    rep = reference.analyze(net, data, dec, features=FEATS)
    assert rep["n_disagree"] == 2 and rep["n_listed"] == 2
    rows = {r["index"]: r for r in rep["disagreements"]}
    assert rows[near]["within_rounding"] and not rows[far]["within_rounding"]
    assert rep["n_disagreements_beyond_rounding"] == 1 and not rep["all_disagreements_within_rounding"]
    assert set(rows[far]["inputs"]) == set(FEATS) and rows[far]["decision"] != rows[far]["reference_decision"]
    assert reference.analyze(net, data, ref)["n_disagree"] == 0
    assert reference.analyze(net, data, dec, max_listed=1)["n_listed"] == 1


# ---------------------------------------------------------------------------------------------
# ONNX
# ---------------------------------------------------------------------------------------------
def test_onnx_model_is_valid_deterministic_and_self_describing(net, exported):
    onnx = pytest.importorskip("onnx")
    m = onnx.load_from_string((exported / deploy.ONNX_FILE).read_bytes())
    onnx.checker.check_model(m, full_check=True)
    assert [i.name for i in m.graph.input] == ["x"] and [o.name for o in m.graph.output] == [
        "switch",
        "score",
    ]
    assert m.graph.input[0].type.tensor_type.elem_type == onnx.TensorProto.DOUBLE
    props = {p.key: p.value for p in m.metadata_props}
    assert json.loads(props["features"]) == FEATS and props["weights_sha256"] == c_export.weights_sha256(net)
    assert {n.op_type for n in m.graph.node} <= {
        "Sub",
        "Mul",
        "MatMul",
        "Add",
        "Tanh",
        "GreaterOrEqual",
        "Cast",
    }
    again = deploy.export_files(net, FEATS, model="br")
    assert set(again) == {deploy.ONNX_FILE, deploy.ONNX_F32_FILE, deploy.C_FILE, deploy.H_FILE}
    for name, data in again.items():
        assert (exported / name).read_bytes() == data  # same weights -> same bytes
    other = deploy.export_files(synthetic.law_network(4, seed=2), FEATS, model="br")
    assert all(other[k] != again[k] for k in again)


def test_onnxruntime_float64_decisions_equal_reference(net, data, on_boundary, exported):
    pytest.importorskip("onnxruntime")
    from boostnet.export.onnx_export import OnnxRunner

    sw, sc = OnnxRunner((exported / deploy.ONNX_FILE).read_bytes()).run(data)
    assert sw.dtype == np.int64 and sw.shape == (len(data),)
    rep = reference.analyze(net, data, sw, scores=sc, precision="float64", features=FEATS)
    assert rep["n_disagreements_beyond_rounding"] == 0 and rep["score_diff_within_bound"]
    assert rep["n_disagree"] <= rep["n_at_risk"]
    assert np.array_equal(sw[~on_boundary], reference.reference_decision(net, data[~on_boundary]))
    one_sw, one_sc = OnnxRunner((exported / deploy.ONNX_FILE).read_bytes()).run(data[:1])  # batch of 1
    assert one_sw[0] == sw[0] and one_sc[0] == sc[0]


def test_onnxruntime_float32_disagreements_sit_at_the_threshold(net, data, exported):
    pytest.importorskip("onnxruntime")
    from boostnet.export.onnx_export import OnnxRunner

    sw, sc = OnnxRunner((exported / deploy.ONNX_F32_FILE).read_bytes()).run(data)
    rep = reference.analyze(net, data, sw, scores=sc, precision="float32", features=FEATS)
    assert rep["n_disagree"] > 0  # the boundary samples are chosen to provoke them
    assert rep["all_disagreements_within_rounding"] and rep["score_diff_within_bound"]
    assert all(r["within_rounding"] for r in rep["disagreements"])


def test_onnxruntime_float32_tanh_within_the_assumed_accuracy():
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    import onnxruntime as ort
    from onnx import TensorProto, helper

    g = helper.make_graph(
        [helper.make_node("Tanh", ["x"], ["y"])],
        "t",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N"])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N"])],
    )
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    sess = ort.InferenceSession(m.SerializeToString(), providers=["CPUExecutionProvider"])
    x = np.linspace(-12, 12, 2_000_001, dtype=np.float32)
    y = sess.run(None, {"x": x})[0].astype(np.float64)
    assert np.max(np.abs(y - np.tanh(x.astype(np.float64)))) <= reference.TANH_ULPS * 2.0**-24


# ---------------------------------------------------------------------------------------------
# C
# ---------------------------------------------------------------------------------------------
def test_c_source_is_plain_c99_without_dynamic_memory(net, exported):
    src, hdr = (exported / deploy.C_FILE).read_text(), (exported / deploy.H_FILE).read_text()
    includes = re.findall(r"#include\s+(\S+)", src + hdr)
    assert sorted(includes) == ['"boostnet_ann.h"', "<math.h>"]
    for word in ("malloc", "calloc", "realloc", "free(", "printf", "static bn_real *"):
        assert word not in src
    assert "int boostnet_ann_decide(double vref_v, double vc_v, double il_a);" in hdr
    assert (
        "void boostnet_ann_decide_batch(const double *vref_v, const double *vc_v, const double *il_a, "
        "int *out, int n);" in hdr
    )
    assert re.search(r"static const bn_real W1\[N_HID \* N_IN\]", src)
    assert c_export.weights_sha256(net) in src and c_export.weights_sha256(net) in hdr


@needs_cc
@pytest.mark.parametrize("float32", [False, True])
def test_c_compiles_strictly_and_agrees_with_reference(net, data, on_boundary, exported, float32):
    lib = CompiledANN.build(exported, 3, float32=float32)
    assert {"-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-shared", "-fPIC"} <= set(lib.command)
    dec, sc = lib.decide_batch(data), lib.score_batch(data)
    precision = "float32" if float32 else "float64"
    rep = reference.analyze(net, data, dec, scores=sc, precision=precision, features=FEATS)
    assert rep["n_disagreements_beyond_rounding"] == 0 and rep["score_diff_within_bound"]
    if float32:
        assert rep["n_disagree"] > 0 and rep["max_abs_score_diff"] > 1e-9  # really single precision
    else:
        assert np.array_equal(dec[~on_boundary], reference.reference_decision(net, data[~on_boundary]))
        assert rep["max_abs_score_diff"] < 1e-12
    idx = np.arange(0, len(data), 97)
    assert [lib.decide(*data[i]) for i in idx] == list(dec[idx])
    assert [lib.score(*data[i]) for i in idx] == list(sc[idx])
    assert lib.decide(np.nan, 90.0, 5.0) == 0  # NaN measurement -> switch OFF


@needs_cc
def test_c_header_works_from_a_c_main(exported, tmp_path):
    main = tmp_path / "main.c"
    main.write_text(
        '#include "boostnet_ann.h"\nint main(void) {\n'
        "    double v[2] = {95.0, 95.0}, c[2] = {94.0, 96.0}, i[2] = {1.0, 30.0};\n"
        "    int out[2];\n    boostnet_ann_decide_batch(v, c, i, out, 2);\n"
        "    return !(out[0] == boostnet_ann_decide(95.0, 94.0, 1.0) && out[0] == 1 && out[1] == 0"
        " && BOOSTNET_ANN_N_INPUTS == 3);\n}\n"
    )
    exe = tmp_path / "a.out"
    c_export.compile_c([main, exported / deploy.C_FILE], exe, shared=False, extra=[f"-I{exported}"])
    import subprocess

    assert subprocess.run([str(exe)], check=False).returncode == 0


# ---------------------------------------------------------------------------------------------
# closed loop
# ---------------------------------------------------------------------------------------------
@needs_cc
def test_closed_loop_c_controller_equals_numpy_controller(net, exported):
    scenarios = [parse_scenario(SHORT), load_scenario("paper_load_double", SCENARIO_DIR).truncated(0.1)]
    ctrl = CtypesANNController.from_export(exported, FEATS)
    loop = deploy.closed_loop_check(ANNController(net, FEATS, name="ann_br"), ctrl, scenarios, PAPER)
    for name, r in loop.items():
        assert r["decisions_equal"] and r["metrics_equal"] and r["max_abs_metric_diff"] == 0.0, (name, r)
        assert r["diverged"] == [False, False]
    assert loop["short_step"]["steps"] == 3001


def test_ctypes_controller_checks_its_features(exported):
    from boostnet.errors import ConfigError

    if c_export.find_compiler() is None:
        pytest.skip("no C compiler")
    lib = CompiledANN.build(exported, 3)
    with pytest.raises(ConfigError):
        CtypesANNController(lib, ["vref_v", "bogus", "il_a"])
    with pytest.raises(ConfigError):
        CtypesANNController(lib, ["vref_v", "vc_v"])


# ---------------------------------------------------------------------------------------------
# the stage
# ---------------------------------------------------------------------------------------------
def _inputs(root: Path, net):
    save_network(root / "train" / "br", net, {"model": "br", "features": FEATS})
    mlp = dict(net, y_gain=np.array(4.0), y_offset=np.array(-2.0), threshold=np.array(0.0))  # a logit net
    save_network(root / "train" / "mlp", mlp, {"model": "mlp", "features": FEATS})
    artifact_io.write_parquet(synthetic.uniform_samples(1500, seed=5), root / "split" / "test.parquet")
    for s in ("train", "split"):  # made here, not by those stages: recorded by the import step
        adopt(root, s, "tests/test_export.py")


def test_stage_writes_verified_deterministic_exports(tmp_path, net):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    sc = tmp_path / "short.yaml"
    sc.write_text(json.dumps(SHORT))  # JSON is YAML
    outs = []
    for j in range(2):
        root = tmp_path / f"d{j}"
        _inputs(root, net)
        summary = stage.run(make_cfg(f"paths.data_dir={root}", f"++export.closed_loop=[{sc}]"))
        assert set(summary) == {"br", "mlp"}
        outs.append(
            {p.relative_to(root / "export").as_posix(): p.read_bytes() for p in files_under(root / "export")}
        )
    assert outs[0] == outs[1]
    assert set(outs[0]) == {"meta.json"} | {
        f"{m}/{f}"
        for m in ("br", "mlp")
        for f in (
            "controller.onnx",
            "controller_f32.onnx",
            "boostnet_ann.c",
            "boostnet_ann.h",
            "verification.json",
        )
    }
    for m in ("br", "mlp"):
        ver = json.loads(outs[0][f"{m}/verification.json"])
        assert ver["model"] == m and ver["n_samples"] == 1500 and ver["features"] == FEATS
        for key in ("onnx_float64", "onnx_float32"):
            assert ver["checks"][key]["status"] == "ran"
            assert ver["checks"][key]["n_disagreements_beyond_rounding"] == 0
        assert ver["checks"]["onnx_float64"]["n_disagree"] == 0
        if c_export.find_compiler() is not None:
            assert ver["passed"] is True
            assert ver["checks"]["c_float64"]["n_disagree"] == 0
            assert ver["checks"]["c_float64"]["per_call_equals_batch"] is True
            assert ver["closed_loop"]["short_step"]["decisions_equal"] is True
        assert ver["files"]["controller.onnx"] == artifact_io.file_sha256(
            tmp_path / "d0" / "export" / m / "controller.onnx"
        )


def test_stage_missing_network_names_train_and_writes_nothing(tmp_path):
    out = tmp_path / "data"
    artifact_io.write_parquet(synthetic.uniform_samples(10), out / "split" / "test.parquet")
    before = files_under(out)
    r = run_stage("export", f"paths.data_dir={out}", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "train" in lines[0] and lines[0].startswith("error: ")
    assert files_under(out) == before


def test_stage_missing_test_split_names_split(tmp_path, net):
    out = tmp_path / "data"
    _inputs(out, net)
    (out / "split" / "test.parquet").unlink()
    r = run_stage("export", f"paths.data_dir={out}", cwd=tmp_path)
    assert r.returncode == 2 and "split" in r.stderr and "make split" in r.stderr
    assert not (out / "export").exists()


@pytest.mark.parametrize(
    "override,needle",
    [
        ("train.models=[br,svm]", "train.models"),
        ("++export.cc=false", "export.cc"),
        ("++export.max_listed=-1", "export.max_listed"),
        ("++export.activation=relu", "export.activation"),
    ],
)
def test_stage_rejects_bad_config(tmp_path, override, needle):
    r = run_stage("export", f"paths.data_dir={tmp_path / 'data'}", override, cwd=tmp_path)
    assert r.returncode == 2 and needle in r.stderr and files_under(tmp_path / "data") == []


def test_stage_exits_1_when_verification_fails_but_keeps_the_evidence(tmp_path, net):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    out = tmp_path / "data"
    _inputs(out, net)
    r = run_stage(
        "export", f"paths.data_dir={out}", "train.models=[br]", "++export.cc=/bin/false", cwd=tmp_path
    )
    assert r.returncode == 1 and "verification did not pass for br" in r.stderr, r.stderr
    ver = json.loads((out / "export" / "br" / "verification.json").read_text())
    assert ver["passed"] is False and ver["checks"]["c_float64"]["status"] == "failed"
    assert ver["checks"]["onnx_float64"]["n_disagree"] == 0 and ver["closed_loop"]["status"] == "skipped"


def test_stage_without_compiler_writes_sources_and_skips_c_checks(tmp_path, net):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    out = tmp_path / "data"
    _inputs(out, net)
    r = run_stage(
        "export", f"paths.data_dir={out}", "train.models=[mlp]", f"++export.cc={tmp_path}/no-cc", cwd=tmp_path
    )
    assert r.returncode == 0 and "C checks skipped" in r.stderr, r.stderr
    ver = json.loads((out / "export" / "mlp" / "verification.json").read_text())
    assert ver["passed"] is True and ver["complete"] is False
    assert (
        ver["checks"]["c_float32"]["status"] == "skipped"
        and (out / "export" / "mlp" / "boostnet_ann.c").is_file()
    )


@needs_cc
def test_feature_list_reaches_training_export_c_and_the_closed_loop(tmp_path):
    """Issue 29: a network on (vref, vc, il, io_a) -- the measured output current, derived from the
    paper samples' load for training -- is trained with those inputs, exported with them (C and its
    header name io_a), and the compiled C controller drives the closed loop exactly as numpy does."""
    from boostnet.learning import search as grid
    from boostnet.learning.trainbr import BRNetwork

    feats = ["vref_v", "vc_v", "il_a", "io_a"]
    from boostnet.controllers.mpc import MPC
    from boostnet.simulation import simulate

    res = simulate([parse_scenario(SHORT)], MPC(), PAPER)
    df = pd.DataFrame(
        {
            "t_s": res.t_s,
            "vref_v": res.vref_v[:, 0],
            "vc_v": res.vc_v[:, 0],
            "il_a": res.il_a[:, 0],
            "s_opt": res.decision[:, 0].astype(np.int64),
            "load_ohm": res.load_ohm[:, 0],
            "vin_v": res.vin_v[:, 0],
        }
    )
    data = grid.load_split({"train": df, "val": df}, feats)  # io_a derived: v / R
    X, y = data["train"]
    assert X.shape[1] == 4 and np.allclose(X[:, 3], df["vc_v"] / df["load_ohm"])
    est = BRNetwork(hidden=3, random_state=0, epochs=30).fit(X, y)
    from boostnet import network

    arrays = network.br_to_network(est)
    assert arrays["W1"].shape[1] == 4 and np.any(arrays["W1"][:, 3] != 0)  # io_a is an input
    out = tmp_path / "export"
    deploy.write_export(arrays, feats, out, model="br", onnx=False)
    src = (out / "boostnet_ann.c").read_text()
    assert "double io_a" in src and "double io_a" in (out / "boostnet_ann.h").read_text()
    ctrl = CtypesANNController.from_export(out, feats)
    scenarios = [parse_scenario(SHORT)]
    loop = deploy.closed_loop_check(ANNController(arrays, feats, name="ann_br"), ctrl, scenarios, PAPER)
    r = loop["short_step"]
    assert r["decisions_equal"] and r["metrics_equal"], r


# ---------------------------------------------------------------------------------------------
# export.activation: the rational approximation of tansig
# ---------------------------------------------------------------------------------------------
def test_rational_activation_error_is_within_its_stated_bound():
    # numpy's tanh as the oracle, densely over the range the clamp covers and beyond
    z = np.linspace(-12.0, 12.0, 2_400_001)
    z2 = z * z
    r = z * (135135 + z2 * (17325 + z2 * (378 + z2))) / (135135 + z2 * (62370 + z2 * (3150 + z2 * 28)))
    r = np.where(z > 4.97, 1.0, np.where(z < -4.97, -1.0, r))
    err = np.abs(r - np.tanh(z)).max()
    assert 5e-5 < err <= c_export.ACTIVATION_ERROR["rational"]  # the bound is tight, not loose
    assert "135135 + z2 * ((bn_real)17325" in c_export._RATIONAL  # the formula above is the C one


def test_rational_export_is_verified_within_rounding_and_its_error(net, data, tmp_path):
    pytest.importorskip("onnxruntime")
    if c_export.find_compiler() is None:
        pytest.skip("no C compiler")
    deploy.write_export(net, FEATS, tmp_path, model="br", activation="rational")
    assert "Activation: rational" in (tmp_path / "boostnet_ann.c").read_text()
    rep = deploy.verify(net, FEATS, tmp_path, data, activation="rational")
    c64 = rep["checks"]["c_float64"]
    assert rep["c_activation"] == "rational" and rep["passed"] is True
    assert c64["score_diff_within_bound"] is True and c64["n_disagreements_beyond_rounding"] == 0
    # The approximation's error is what the bound had to add: rounding alone does not cover it.
    lib = CompiledANN.build(tmp_path, len(FEATS))
    diff = np.abs(lib.score_batch(data) - reference.reference_score(net, data))
    assert np.any(diff > reference.rounding_bound(net, data, "float64") * 2)
    # The tansig default writes no activation record (its bytes are as before the option).
    deploy.write_export(net, FEATS, tmp_path / "t", model="br")
    assert "c_activation" not in deploy.verify(net, FEATS, tmp_path / "t", data[:50])


def test_closed_loop_rule_of_an_approximate_activation():
    same = {"decisions_equal": True, "diverged": [False, False]}
    parted = {"decisions_equal": False, "diverged": [False, False]}
    runaway = {"decisions_equal": False, "diverged": [False, True]}
    both = {"decisions_equal": False, "diverged": [True, True]}
    assert deploy.closed_loop_passed({"a": same}) and not deploy.closed_loop_passed({"a": parted})
    assert deploy.closed_loop_passed({"a": same, "b": parted, "c": both}, "rational")
    assert not deploy.closed_loop_passed({"a": same, "b": runaway}, "rational")


def test_stage_exports_the_rational_activation_from_config(tmp_path, net):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    if c_export.find_compiler() is None:
        pytest.skip("no C compiler")
    sc = tmp_path / "short.yaml"
    sc.write_text(json.dumps(SHORT))
    root = tmp_path / "d"
    _inputs(root, net)
    summary = stage.run(
        make_cfg(
            f"paths.data_dir={root}",
            "train.models=[br]",
            f"++export.closed_loop=[{sc}]",
            "export.activation=rational",
        )
    )
    ver = json.loads((root / "export" / "br" / "verification.json").read_text())
    assert summary["br"]["passed"] is True and ver["c_activation"] == "rational"
    assert "bn_act(z + B1[i])" in (root / "export" / "br" / "boostnet_ann.c").read_text()
    assert "short_step" in ver["closed_loop"]


def test_deploy_does_not_pass_when_the_per_call_entry_points_disagree_with_the_batch(tmp_path, monkeypatch):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    import numpy as np

    from boostnet.export import deploy, synthetic
    from boostnet.export.c_export import find_compiler
    from boostnet.export.ctypes_controller import CompiledANN

    if find_compiler(None) is None:
        pytest.skip("no C compiler")
    net = synthetic.law_network(4, seed=1)
    feats = ["vref_v", "vc_v", "il_a"]
    deploy.write_export(net, feats, tmp_path, model="br", onnx=True)
    X = synthetic.uniform_samples(200, seed=2)[feats].to_numpy()
    assert deploy.verify(net, feats, tmp_path, X)["passed"]
    real = CompiledANN.decide
    monkeypatch.setattr(CompiledANN, "decide", lambda self, *row: 1 - real(self, *row))  # per call wrong
    ver = deploy.verify(net, feats, tmp_path, X)
    assert ver["checks"]["c_float64"]["per_call_equals_batch"] is False and ver["passed"] is False
    assert np.isfinite(X).all()
