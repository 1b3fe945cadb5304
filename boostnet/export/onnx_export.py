"""ONNX export of a trained network, input scaling and threshold included, built with onnx.helper.

Graph (opset 17, every node a standard operator; no torch needed)::

    x [N, d] (physical units, features in model.json order)
      -> Sub x_min -> Mul gain -> Sub 1          (mapminmax to [-1, 1])
      -> MatMul W1^T -> Add b1 -> Tanh
      -> MatMul W2 -> Add b2 -> Mul y_gain -> Add y_offset  = score [N] (network output, target units)
      -> GreaterOrEqual threshold -> Cast int64             = switch [N] (1 = switch ON)

``precision="float64"`` (the default export, ``controller.onnx``) computes in double like the
numpy reference, so decisions agree except where a score is within a few float64 ulps of the
threshold. ``precision="float32"`` (``controller_f32.onnx``) takes and computes float32, for
runtimes without double kernels; its disagreements are analysed in verification.json.
Serialisation is deterministic: the same weights give the same bytes.
"""

from __future__ import annotations

import json

import numpy as np

from ..network import as_arrays
from .reference import input_gain

OPSET = 17
IR_VERSION = 8  # the IR of opset 17 (onnx 1.12); onnxruntime >= 1.13 reads it
INPUT = "x"
OUTPUTS = ("switch", "score")


def _onnx():
    from . import require

    return require("onnx")


def build_model(
    arrays: dict, features: list[str], *, precision: str = "float64", metadata: dict | None = None
):
    """The ``onnx.ModelProto`` of the network (checked with onnx.checker)."""
    onnx = _onnx()
    from onnx import TensorProto, helper, numpy_helper

    if precision not in ("float64", "float32"):
        raise ValueError(f"precision must be float64 or float32, got {precision!r}")
    a = as_arrays(arrays)
    h, d = a["W1"].shape
    if len(features) != d:
        raise ValueError(f"{len(features)} features for a network with {d} inputs")
    np_t = np.float64 if precision == "float64" else np.float32
    elem = TensorProto.DOUBLE if precision == "float64" else TensorProto.FLOAT

    consts = {
        "x_min": a["x_min"],
        "x_gain": input_gain(a),
        "one": np.array(1.0),
        "W1T": np.ascontiguousarray(a["W1"].T),
        "b1": a["b1"],
        "W2": a["W2"],
        "b2": a["b2"],
        "y_gain": a["y_gain"],
        "y_offset": a["y_offset"],
        "threshold": a["threshold"],
    }
    inits = [numpy_helper.from_array(np.asarray(v, dtype=np_t), name=k) for k, v in consts.items()]
    node = helper.make_node
    nodes = [
        node("Sub", [INPUT, "x_min"], ["x_shift"], name="scale_sub"),
        node("Mul", ["x_shift", "x_gain"], ["x_scaled01"], name="scale_mul"),
        node("Sub", ["x_scaled01", "one"], ["x_scaled"], name="scale_center"),
        node("MatMul", ["x_scaled", "W1T"], ["z0"], name="hidden_matmul"),
        node("Add", ["z0", "b1"], ["z"], name="hidden_bias"),
        node("Tanh", ["z"], ["hidden"], name="hidden_tanh"),
        node("MatMul", ["hidden", "W2"], ["y0"], name="output_matmul"),
        node("Add", ["y0", "b2"], ["y"], name="output_bias"),
        node("Mul", ["y", "y_gain"], ["y_target"], name="target_gain"),
        node("Add", ["y_target", "y_offset"], ["score"], name="target_offset"),
        node("GreaterOrEqual", ["score", "threshold"], ["switch_bool"], name="threshold"),
        node("Cast", ["switch_bool"], ["switch"], to=TensorProto.INT64, name="switch_int"),
    ]
    graph = helper.make_graph(
        nodes,
        "boostnet_ann",
        inputs=[helper.make_tensor_value_info(INPUT, elem, ["N", d])],
        outputs=[
            helper.make_tensor_value_info("switch", TensorProto.INT64, ["N"]),
            helper.make_tensor_value_info("score", elem, ["N"]),
        ],
        initializer=inits,
        doc_string=(
            f"{d}-{h}-1 tanh network: switch decision of the boost converter's MPC. Input x [N, {d}] "
            f"in physical units, columns {list(features)}; outputs switch (int64, 1 = ON, "
            f"score >= threshold) and score (network output in target units)."
        ),
    )
    import boostnet

    model = helper.make_model(
        graph,
        producer_name="boostnet",
        producer_version=boostnet.__version__,
        opset_imports=[helper.make_opsetid("", OPSET)],
        ir_version=IR_VERSION,
    )
    props = {
        "features": json.dumps(list(features)),
        "precision": precision,
        "threshold": repr(float(a["threshold"])),
        **{k: str(v) for k, v in (metadata or {}).items()},
    }
    helper.set_model_props(model, dict(sorted(props.items())))
    onnx.checker.check_model(model, full_check=True)
    return model


def to_bytes(model) -> bytes:
    return model.SerializeToString(deterministic=True)


def export_bytes(
    arrays: dict, features: list[str], *, precision: str = "float64", metadata: dict | None = None
) -> bytes:
    return to_bytes(build_model(arrays, features, precision=precision, metadata=metadata))


class OnnxRunner:
    """An onnxruntime session on the exported model: ``run(X) -> (switch, score)``."""

    def __init__(self, model_bytes: bytes, *, threads: int = 1):
        from . import require

        ort = require("onnxruntime")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(
            model_bytes, sess_options=opts, providers=["CPUExecutionProvider"]
        )
        inp = self.session.get_inputs()[0]
        self.dtype = np.float64 if inp.type == "tensor(double)" else np.float32

    def run(self, X) -> tuple[np.ndarray, np.ndarray]:
        X = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype=np.float64)), dtype=self.dtype)
        switch, score = self.session.run(list(OUTPUTS), {INPUT: X})
        return switch, score.astype(np.float64)
