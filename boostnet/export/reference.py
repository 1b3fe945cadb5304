"""The numpy reference of an exported network: checked arrays, float64 scores, rounding bounds.

The network is the project's common format (``boostnet.network``): a d-h-1 net,

    xs    = (x - x_min) * g - 1,        g = 2 / (x_max - x_min)  (1 where the range is 0: mapminmax)
    score = (W2 . tanh(W1 xs + b1) + b2) * y_gain + y_offset
    switch ON  <=>  score >= threshold

``reference_score`` is the project's own numpy forward pass (``boostnet.network.forward``,
the one the closed-loop ANN controller uses); ``score_numpy`` the same formula in any dtype.
``rounding_bound`` is a per-sample a-priori bound on |score computed in a given precision - exact
score|: an exported model's decision can differ from the reference's only where the reference score
lies within that bound (plus the reference's own float64 bound) of the threshold; ``analyze``
checks every disagreement against it.
"""

from __future__ import annotations

import numpy as np

from ..network import as_arrays, forward, mapminmax_gain

UNIT_ROUNDOFF = {"float32": 2.0**-24, "float64": 2.0**-53}
# Accuracy of tanh in units of the rounding unit, absolute (|tanh| <= 1): glibc's tanh/tanhf are
# within 2 ulp, onnxruntime's float kernel is a rational approximation within a few ulp; 16 covers both
# with room (checked against onnxruntime on a dense grid in tests/test_export.py).
TANH_ULPS = 16.0
SAFETY = 2.0  # the bound is first order in the rounding unit; doubled to stay a bound


def input_gain(a: dict) -> np.ndarray:
    return mapminmax_gain(a["x_min"], a["x_max"])


def score_numpy(arrays: dict, X, dtype=np.float64) -> np.ndarray:
    """The formula of the module docstring, every operation in ``dtype`` (the C code's op order)."""
    a = as_arrays(arrays)
    t = np.dtype(dtype).type
    X = np.atleast_2d(np.asarray(X, dtype=np.float64)).astype(dtype)
    c = {k: v.astype(dtype) for k, v in a.items()}
    g = input_gain(a).astype(dtype)
    xs = (X - c["x_min"]) * g - t(1)
    hid = np.tanh(xs @ c["W1"].T + c["b1"])
    y = hid @ c["W2"] + c["b2"]
    return (y * c["y_gain"] + c["y_offset"]).astype(np.float64)


def reference_score(arrays: dict, X) -> np.ndarray:
    """Float64 score of the project's numpy forward pass (shape (N,))."""
    return np.asarray(
        forward(as_arrays(arrays), np.atleast_2d(np.asarray(X, dtype=np.float64))), dtype=np.float64
    ).ravel()


def reference_decision(arrays: dict, X) -> np.ndarray:
    return (reference_score(arrays, X) >= float(np.asarray(arrays["threshold"]).ravel()[0])).astype(np.int64)


def rounding_bound(arrays: dict, X, precision: str = "float32", activation_error: float = 0.0) -> np.ndarray:
    """Per-sample bound on |score evaluated in ``precision`` - exact score| (shape (N,)).

    Running error analysis of the forward pass with unit roundoff u, every constant and the
    input itself rounded to ``precision`` first, dot products of n terms within gamma_n (any
    summation order, fused multiply-adds included), tanh within TANH_ULPS * u (absolute) and
    its slope bounded on the interval the pre-activation can be in; plus the threshold's own
    rounding. Doubled (SAFETY) because it is first order.
    """
    u = UNIT_ROUNDOFF[precision]
    a = as_arrays(arrays)
    X = np.atleast_2d(np.asarray(X, dtype=np.float64))
    h, d = a["W1"].shape

    def gamma(n):
        return n * u / (1 - n * u)

    g = input_gain(a)
    t = X - a["x_min"]
    # t = fl(fl(x) - fl(x_min)); s = fl(t * fl(g)); xs = fl(s - 1)
    e_t = u * (np.abs(X) + np.abs(a["x_min"])) + u * np.abs(t)
    s = t * g
    e_s = np.abs(g) * e_t + 2 * u * np.abs(s)
    xs = s - 1.0
    e_xs = e_s + u * np.abs(xs)
    # pre-activation z = W1 xs + b1 with rounded weights: propagated + weight rounding + summation
    aW1 = np.abs(a["W1"])
    mag = np.abs(xs) @ aW1.T + np.abs(a["b1"])
    z = xs @ a["W1"].T + a["b1"]
    e_z = e_xs @ aW1.T + u * mag + gamma(d + 1) * mag
    hid = np.tanh(z)
    # |tanh(z') - tanh(z)| <= e_z * max tanh' on [z - e_z, z + e_z]; tanh' is largest nearest 0
    slope = 1.0 - np.tanh(np.maximum(np.abs(z) - e_z, 0.0)) ** 2
    e_h = e_z * slope + TANH_ULPS * u + activation_error  # an approximate tanh adds its own error
    aW2 = np.abs(a["W2"])
    mag_y = np.abs(hid) @ aW2 + np.abs(a["b2"])
    y = hid @ a["W2"] + a["b2"]
    e_y = e_h @ aW2 + u * mag_y + gamma(h + 1) * mag_y
    ag, ao = abs(float(a["y_gain"])), abs(float(a["y_offset"]))
    e_score = ag * e_y + 3 * u * (np.abs(y) * ag + ao) + u * abs(float(a["threshold"]))
    return SAFETY * e_score


def analyze(
    arrays: dict,
    X,
    decisions,
    *,
    scores=None,
    features=None,
    precision: str = "float32",
    max_listed: int = 50,
    ref_score=None,
    activation_error: float = 0.0,
) -> dict:
    """Compare an exported model's decisions with the numpy reference; explain every disagreement.

    Each disagreement lists its inputs, the reference score and its margin to the threshold, and
    whether it sits at the threshold within ``precision`` rounding (|margin| <= rounding_bound) -
    i.e. whether rounding alone can explain it. ``activation_error``: the absolute error of an
    approximate activation against tanh (the export's ``rational``), added to the bound. ``n_at_risk`` counts the samples whose reference
    score lies that close to the threshold at all (the only ones that can flip).
    """
    X = np.atleast_2d(np.asarray(X, dtype=np.float64))
    dec = np.asarray(decisions).astype(np.int64).ravel()
    if dec.shape[0] != X.shape[0]:
        raise ValueError(f"{dec.shape[0]} decisions for {X.shape[0]} samples")
    thr = float(np.asarray(arrays["threshold"]).ravel()[0])
    ref = reference_score(arrays, X) if ref_score is None else np.asarray(ref_score, dtype=np.float64)
    ref_dec = (ref >= thr).astype(np.int64)
    margin = ref - thr
    bound64 = rounding_bound(arrays, X, "float64")  # the reference's own rounding
    bound = rounding_bound(arrays, X, precision, activation_error) + bound64
    at_risk = np.abs(margin) <= bound
    bad = np.flatnonzero(dec != ref_dec)
    names = list(features) if features is not None else [f"x{j}" for j in range(X.shape[1])]
    out = {
        "precision": precision,
        "n": int(X.shape[0]),
        "n_disagree": int(bad.size),
        "agreement": float(1.0 - bad.size / max(X.shape[0], 1)),
        "n_at_risk": int(at_risk.sum()),
        "all_disagreements_within_rounding": bool(np.all(at_risk[bad])),
        "n_disagreements_beyond_rounding": int(np.sum(~at_risk[bad])),
        "max_rounding_bound": float(bound.max()) if bound.size else 0.0,
        "min_abs_margin": float(np.abs(margin).min()) if margin.size else None,
    }
    if scores is not None:
        sc = np.asarray(scores, dtype=np.float64).ravel()
        diff = np.abs(sc - ref)
        out["max_abs_score_diff"] = float(diff.max()) if diff.size else 0.0
        out["score_diff_within_bound"] = bool(np.all(diff <= bound))
    rows = []
    for i in bad[:max_listed]:
        row = {
            "index": int(i),
            "inputs": {n: float(v) for n, v in zip(names, X[i])},
            "reference_score": float(ref[i]),
            "margin": float(margin[i]),
            "reference_decision": int(ref_dec[i]),
            "decision": int(dec[i]),
            "rounding_bound": float(bound[i]),
            "within_rounding": bool(at_risk[i]),
            "within_float64_rounding": bool(abs(margin[i]) <= 2 * bound64[i]),
        }
        if scores is not None:
            row["score"] = float(sc[i])
        rows.append(row)
    out["disagreements"] = rows
    out["n_listed"] = len(rows)
    return out
