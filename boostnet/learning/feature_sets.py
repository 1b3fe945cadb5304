"""Is the expert's decision a function of the network's inputs? The leave-one-group-out k-NN error of
its labels on each feature set, beside the base rate.

A model-free test of learnability: if the k nearest training samples (from other episodes or load
levels, so that time neighbours cannot leak) do not predict a sample's label much better than always
answering the majority class, no network of any size learns the label from those inputs. It measured
the long-horizon expert's labels at 26-29 % error on (v, i) against a 25.6 % base rate (issue 29),
and 1.5 % for the N = 1 expert.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: The feature sets tested (``used``, when given and not among them, is added).
FEATURE_SETS = (
    ("vref_v", "vc_v", "il_a"),  # the paper's (a constant Vref adds nothing to a distance)
    ("vref_v", "vc_v", "il_a", "io_a"),  # ... and the measured output current
    ("vref_v", "vc_v", "il_a", "iff_a"),  # ... and the expert's feed-forward current v io / Vin
)
KS = (1, 15)


def groups_of(df: pd.DataFrame) -> tuple[np.ndarray, str]:
    """(group per row, what a group is): episodes where the data has several, else the load levels."""
    if "episode" in df and df["episode"].nunique() > 1:
        return df["episode"].to_numpy(), "episode"
    return df["load_ohm"].to_numpy(), "load level"


def knn_errors(df: pd.DataFrame, used: list[str] | None = None, ks=KS) -> dict:
    """Leave-one-group-out k-NN error per feature set, on ``df`` (samples with the feature columns,
    ``s_opt`` and ``episode`` or ``load_ohm``). Features scaled to unit variance on each training fold
    (a constant column keeps scale 1)."""
    from sklearn.neighbors import KNeighborsClassifier

    y = df["s_opt"].to_numpy(dtype=np.int64)
    g, what = groups_of(df)
    levels = np.unique(g)
    sets = [tuple(s) for s in FEATURE_SETS]
    if used is not None and tuple(used) not in sets:
        sets.append(tuple(used))
    out = []
    for fs in sets:
        X = df[list(fs)].to_numpy(dtype=np.float64)
        wrong = {k: 0 for k in ks}
        for lev in levels:
            te = g == lev
            tr = ~te
            mu, sd = X[tr].mean(axis=0), X[tr].std(axis=0)
            sd = np.where(sd > 0, sd, 1.0)
            Xtr, Xte = (X[tr] - mu) / sd, (X[te] - mu) / sd
            for k in ks:
                clf = KNeighborsClassifier(n_neighbors=min(k, int(tr.sum())), algorithm="kd_tree").fit(
                    Xtr, y[tr]
                )
                wrong[k] += int((clf.predict(Xte) != y[te]).sum())
        out.append(
            {
                "features": list(fs),
                "error": {str(k): wrong[k] / len(y) for k in ks},
            }
        )
    share = float(y.mean())
    return {
        "k": list(ks),
        "group": what,
        "groups": int(levels.size),
        "rows": int(len(y)),
        "base_rate": min(share, 1.0 - share),
        "sets": out,
    }
