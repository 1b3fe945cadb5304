"""A hand-built network and data for tests and benchmarks that run without trained weights.

``law_network`` encodes the current-reference law of docs/paper-notes.md section 3 in the common network
format: switch ON while ``il < min(K (vref - vc) + b, I_max)`` (K = 10 A/V, b = 6.5 A,
I_max = 40 A), as the AND of two steep tanh units; further hidden units get small random weights
so that every weight of the export is exercised. On the paper plant it regulates like the MPC
(95 V at 20 ohm, ~86 ms to the 2 % band, ~5.3 kHz).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

FEATURES = ["vref_v", "vc_v", "il_a"]


def law_network(
    hidden: int = 4,
    *,
    steepness: float = 2.0,
    seed: int = 0,
    k_a_per_v: float = 10.0,
    i_bias_a: float = 6.5,
    i_max_a: float = 40.0,
) -> dict[str, np.ndarray]:
    if hidden < 2:
        raise ValueError("law_network needs hidden >= 2")
    x_min = np.array([90.0, 60.0, -5.0])
    x_max = np.array([100.0, 110.0, 60.0])
    g = 2.0 / (x_max - x_min)
    rng = np.random.default_rng(seed)
    W1 = rng.normal(0.0, 0.5, (hidden, 3))
    b1 = rng.normal(0.0, 0.5, hidden)
    W2 = rng.normal(0.0, 0.02, hidden)
    # unit 0: tanh(s (K (vref - vc) + b - il)); unit 1: tanh(s (I_max - il)); in scaled inputs
    for j, (c, bias) in enumerate(
        ((np.array([k_a_per_v, -k_a_per_v, -1.0]), i_bias_a), (np.array([0.0, 0.0, -1.0]), i_max_a))
    ):
        W1[j] = steepness * c / g
        b1[j] = steepness * (np.sum(c * (1.0 / g + x_min)) + bias)
        W2[j] = 0.25
    return {
        "W1": W1,
        "b1": b1,
        "W2": W2,
        "b2": np.array(-0.25),
        "x_min": x_min,
        "x_max": x_max,
        "y_gain": np.array(1.0),
        "y_offset": np.array(0.5),
        "threshold": np.array(0.5),
    }


def uniform_samples(n: int, seed: int = 0) -> pd.DataFrame:
    """Rows shaped like split/test.parquet, states drawn over the operating range."""
    rng = np.random.default_rng(seed)
    vref = 95.0 + rng.normal(0.0, 0.5, n)
    vc = rng.uniform(70.0, 100.0, n)
    il = rng.uniform(0.0, 40.0, n)
    s = (il < np.minimum(10.0 * (vref - vc) + 6.5, 40.0)).astype(np.int64)
    return pd.DataFrame({"t_s": np.arange(n) * 5e-5, "vref_v": vref, "vc_v": vc, "il_a": il, "s_opt": s})


def boundary_samples(arrays: dict, n: int, seed: int = 0, features=None) -> np.ndarray:
    """States whose float64 score sits within a few ulps of the threshold (bisection along il_a).

    The hardest inputs for an export: the only ones where rounding can flip a decision.
    """
    from .reference import reference_score

    rng = np.random.default_rng(seed)
    base = uniform_samples(n, seed)[list(features or FEATURES)].to_numpy()
    j = (list(features or FEATURES)).index("il_a")
    lo = np.full(n, -5.0)
    hi = np.full(n, 60.0)
    thr = float(arrays["threshold"])

    def side(v):
        x = base.copy()
        x[:, j] = v
        return reference_score(arrays, x) >= thr

    s_lo = side(lo)
    keep = s_lo != side(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        same = side(mid) == s_lo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    x = base[keep].copy()
    x[:, j] = np.where(rng.random(int(keep.sum())) < 0.5, lo[keep], hi[keep])
    return x
