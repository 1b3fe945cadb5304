"""The common format of the trained 3-h-1 tanh networks (BR and MLP) and their numpy inference.

Arrays (float64)::

    W1 (h, d)  b1 (h,)  W2 (h,)  b2 ()  x_min (d,)  x_max (d,)  y_gain ()  y_offset ()  threshold ()

    xs  = 2 (x - x_min) / (x_max - x_min) - 1          (mapminmax; gain 1 where x_max == x_min)
    out = (W2 . tanh(W1 xs + b1) + b2) * y_gain + y_offset
    decision = out >= threshold

BR: out is the switch state in target units (inverse mapminmax of the 0/1 target), threshold 0.5.
MLP: out is the logit of P(s = 1), y_gain 1, y_offset 0, threshold 0.

On disk (``save_network``): ``weights.npz`` (no pickle) and ``model.json`` (model name, hidden,
features, activation, output kind, plus the caller's metadata). ``forward``/``decide`` are what the
closed-loop ANN controller calls every period, so they are plain numpy without pandas or checks
beyond shapes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from boostnet import artifact_io
from boostnet.errors import ConfigError, MissingArtifactError


def mapminmax_gain(x_min, x_max, ymin: float = -1.0, ymax: float = 1.0) -> np.ndarray:
    """Per-column gain; 1 where the range is zero or not finite (MATLAB's rule)."""
    x_min = np.asarray(x_min, dtype=np.float64)
    x_max = np.asarray(x_max, dtype=np.float64)
    rng = x_max - x_min
    ok = np.isfinite(rng) & (rng != 0)
    return np.where(ok, (ymax - ymin) / np.where(ok, rng, 1.0), 1.0)


FORMAT_NAME = "boostnet.network"
FORMAT_VERSION = 1
ARRAY_KEYS = ("W1", "b1", "W2", "b2", "x_min", "x_max", "y_gain", "y_offset", "threshold")
SCALARS = ("b2", "y_gain", "y_offset", "threshold")
OUTPUT_KINDS = {"br": "target", "mlp": "logit"}  # what `forward` returns for each model
#: The hidden activation a C export may compute: MATLAB's tansig (tanh) or an approximation of it.
C_ACTIVATIONS = ("tansig", "rational")
WEIGHTS_FILE = "weights.npz"
MODEL_FILE = "model.json"


def expected_shapes(hidden: int, n_inputs: int) -> dict[str, tuple]:
    h, d = int(hidden), int(n_inputs)
    return {
        "W1": (h, d),
        "b1": (h,),
        "W2": (h,),
        "b2": (),
        "x_min": (d,),
        "x_max": (d,),
        "y_gain": (),
        "y_offset": (),
        "threshold": (),
    }


def shape_problem(arrays: dict, hidden: int | None = None, n_inputs: int | None = None) -> str | None:
    """None if ``arrays`` is a valid network (of the given size); else a short reason."""
    missing = [k for k in ARRAY_KEYS if k not in arrays]
    if missing:
        return f"missing arrays {missing}"
    W1 = np.shape(arrays["W1"])
    if len(W1) != 2:
        return f"W1 has shape {W1}, expected (hidden, n_inputs)"
    h = W1[0] if hidden is None else int(hidden)
    d = W1[1] if n_inputs is None else int(n_inputs)
    for k, shp in expected_shapes(h, d).items():
        if np.shape(arrays[k]) != shp:
            return f"{k} has shape {np.shape(arrays[k])}, expected {shp} for hidden={h}, n_inputs={d}"
    for k in ARRAY_KEYS:
        a = np.asarray(arrays[k])
        if not np.issubdtype(a.dtype, np.floating) and not np.issubdtype(a.dtype, np.integer):
            return f"{k} has dtype {a.dtype}, expected float"
        if not np.all(np.isfinite(a)):
            return f"{k} has NaN/inf"
    return None


def as_arrays(arrays: dict) -> dict[str, np.ndarray]:
    """Checked float64 copy of a network's arrays (ConfigError if not the common format)."""
    why = shape_problem(arrays)
    if why:
        raise ConfigError("network arrays", sorted(arrays), f"the common network format ({why})")
    return {k: np.array(arrays[k], dtype=np.float64) for k in ARRAY_KEYS}


# ---------------------------------------------------------------------------------------------
# Inference (hot path)
# ---------------------------------------------------------------------------------------------
def forward(arrays: dict, X) -> np.ndarray:
    """Network output in target units (BR: switch state ~0..1; MLP: logit), shape (n,).

    X: (n, d) array in the feature order of the model (a single (d,) row gives shape (1,)).
    """
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    x_min = arrays["x_min"]
    xs = (X - x_min) * mapminmax_gain(x_min, arrays["x_max"]) - 1.0
    z = np.tanh(xs @ arrays["W1"].T + arrays["b1"]) @ arrays["W2"] + arrays["b2"]
    return z * arrays["y_gain"] + arrays["y_offset"]


def decide(arrays: dict, X) -> np.ndarray:
    """Switch decisions (0/1, int64) for each row of X."""
    return (forward(arrays, X) >= arrays["threshold"]).astype(np.int64)


def accuracy(arrays: dict, X, y) -> float:
    return float(np.mean(decide(arrays, X) == np.asarray(y)))


def confusion_matrix(arrays: dict, X, y) -> list[list[int]]:
    """[[tn, fp], [fn, tp]] with 1 = switch ON as the positive class."""
    p, y = decide(arrays, X), np.asarray(y).astype(np.int64)
    return [
        [int(np.sum((y == 0) & (p == 0))), int(np.sum((y == 0) & (p == 1)))],
        [int(np.sum((y == 1) & (p == 0))), int(np.sum((y == 1) & (p == 1)))],
    ]


# ---------------------------------------------------------------------------------------------
# Conversions from the estimators
# ---------------------------------------------------------------------------------------------
def br_to_network(est) -> dict[str, np.ndarray]:
    """Common-format arrays of a fitted ``BRNetwork`` (its target scaler folded into gain/offset)."""
    a = est.to_arrays()
    y_min, y_max = np.ravel(a["y_min"])[0], np.ravel(a["y_max"])[0]
    g = float(mapminmax_gain(y_min, y_max))  # inverse mapminmax: y = (ys + 1) / g + y_min
    return as_arrays(
        {
            "W1": a["W1"],
            "b1": a["b1"],
            "W2": a["W2"],
            "b2": np.ravel(a["b2"])[0],
            "x_min": a["x_min"],
            "x_max": a["x_max"],
            "y_gain": 1.0 / g,
            "y_offset": y_min + 1.0 / g,
            "threshold": float(est.threshold),
        }
    )


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------
def save_network(directory, arrays: dict, metadata: dict) -> Path:
    """Write ``weights.npz`` + ``model.json``; metadata needs ``model`` and ``features``."""
    a = as_arrays(arrays)
    h, d = a["W1"].shape
    model = metadata.get("model")
    if model not in OUTPUT_KINDS:
        raise ConfigError("metadata.model", model, f"one of {sorted(OUTPUT_KINDS)}")
    features = list(metadata.get("features") or [])
    if len(features) != d:
        raise ConfigError("metadata.features", features, f"{d} feature names (W1 has {d} inputs)")
    if metadata.get("hidden", h) != h:
        raise ConfigError("metadata.hidden", metadata["hidden"], f"{h} (the shape of W1)")
    meta = dict(metadata)
    meta.update(
        {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "model": model,
            "hidden": int(h),
            "n_inputs": int(d),
            "features": features,
            "activation": "tanh",
            "output": OUTPUT_KINDS[model],
            "input_scaling": "mapminmax[-1,1]",
            "array_keys": list(ARRAY_KEYS),
        }
    )
    directory = Path(directory)
    artifact_io.write_npz(a, directory / WEIGHTS_FILE)
    artifact_io.write_json(meta, directory / MODEL_FILE)
    return directory


def load_network(directory, stage: str = "train") -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, metadata) from ``save_network``; anything missing or inconsistent is one clear line."""
    directory = Path(directory)
    for f in (MODEL_FILE, WEIGHTS_FILE):
        if not (directory / f).is_file():
            raise MissingArtifactError(directory / f, stage)
    return parse_network(
        (directory / WEIGHTS_FILE).read_bytes(), (directory / MODEL_FILE).read_bytes(), directory, stage
    )


def parse_network(weights: bytes, model: bytes, directory, stage: str = "train"):
    """:func:`load_network` on the two files' bytes (read once, as lineage hashed them)."""
    directory = Path(directory)
    meta_path = directory / MODEL_FILE
    meta = artifact_io.parse_json(model, meta_path, stage)
    arrays = artifact_io.parse_npz(weights, directory / WEIGHTS_FILE, stage)
    if meta.get("format") != FORMAT_NAME:
        raise MissingArtifactError(
            meta_path, stage, f"not a {FORMAT_NAME} model (format={meta.get('format')!r})"
        )
    if meta.get("format_version") != FORMAT_VERSION:
        raise MissingArtifactError(
            meta_path,
            stage,
            f"format_version {meta.get('format_version')!r}, this code reads {FORMAT_VERSION}",
        )
    try:
        hidden, d = int(meta["hidden"]), len(meta["features"])
    except (KeyError, TypeError, ValueError):
        raise MissingArtifactError(meta_path, stage, "missing 'hidden' or 'features'") from None
    why = shape_problem(arrays, hidden, d)
    if why:
        raise MissingArtifactError(directory / WEIGHTS_FILE, stage, f"inconsistent with model.json ({why})")
    return {k: np.array(arrays[k], dtype=np.float64) for k in ARRAY_KEYS}, meta
