"""Train/validation/test split of the logged samples: random (optionally stratified by class) or
blocked in time.

``random``: a seeded permutation. The samples are a 50 us time series, so most test samples then
have a training sample one period away (:func:`neighbour_share` measures it): a test of
interpolation between neighbours more than of generalisation. ``blocked``: the rows in their
(time) order, the first part for training, the next for validation, the last for testing, so the
test covers a later stretch of the run (other load levels) that training never saw.

Part sizes: n_train = round(f_train n), n_val = round(f_val n) (half up), n_test = the rest. Stratified:
the same totals, shared out over the classes by largest remainder so each part keeps the class
balance to within one row per class. Each part's rows keep the samples' original (time) order.
"""

from __future__ import annotations

import math

import numpy as np

from boostnet.errors import ConfigError

PARTS = ("train", "val", "test")


def check_fractions(fractions: dict) -> dict[str, float]:
    """Each in (0, 1) and summing to 1 within 1e-9; ConfigError names the part (``train``, ...)."""
    out = {}
    for part in PARTS:
        v = fractions.get(part)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 < v < 1:
            raise ConfigError(part, v, "a fraction in (0, 1)")
        out[part] = float(v)
    total = sum(out.values())
    if abs(total - 1.0) > 1e-9:
        key = "train+val+test"
        raise ConfigError(key, float(f"{total:.12g}"), "fractions summing to 1 (within 1e-9)")
    return out


def part_sizes(n: int, fractions: dict[str, float]) -> dict[str, int]:
    n_train = math.floor(fractions["train"] * n + 0.5)  # round half up (not Python's half-even)
    n_val = math.floor(fractions["val"] * n + 0.5)
    sizes = {"train": n_train, "val": n_val, "test": n - n_train - n_val}
    for part, k in sizes.items():
        if k < 1:
            raise ConfigError(part, fractions[part], f"a fraction that leaves >= 1 of the {n} rows")
    return sizes


def _apportion(total: int, weights: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """Integers summing to ``total``, proportional to ``weights`` (largest remainder), <= cap."""
    quota = total * weights / weights.sum()
    k = np.minimum(np.floor(quota).astype(np.int64), cap)
    rest = quota - k
    while k.sum() < total:  # at most a few rounds: one row per class each
        order = np.argsort(-rest, kind="stable")
        for j in order:
            if k.sum() >= total:
                break
            if k[j] < cap[j]:
                k[j] += 1
                rest[j] = -np.inf
        rest[np.isinf(rest)] = 0.0
    return k


METHODS = ("random", "blocked")


def split_indices(
    n: int, fractions: dict, seed: int, labels=None, method: str = "random"
) -> dict[str, np.ndarray]:
    """Sorted row indices of each part. ``labels`` given: stratify by them (``random`` only)."""
    fr = check_fractions(fractions)
    sizes = part_sizes(n, fr)
    if method not in METHODS:
        raise ConfigError("method", method, f"one of {list(METHODS)}")
    if method == "blocked":  # contiguous runs of rows: no shuffling, no stratification
        if labels is not None:
            raise ConfigError(
                "stratify", True, "false with method=blocked (time blocks keep no class balance)"
            )
        cut = np.cumsum([sizes["train"], sizes["val"]])
        return dict(zip(PARTS, np.split(np.arange(n), cut)))
    rng = np.random.default_rng(seed)
    if labels is None:
        perm = rng.permutation(n)
        cut = np.cumsum([sizes["train"], sizes["val"]])
        pieces = np.split(perm, cut)
    else:
        labels = np.asarray(labels)
        classes = np.unique(labels)
        members = [rng.permutation(np.flatnonzero(labels == c)) for c in classes]
        counts = np.array([len(m) for m in members])
        k_train = _apportion(sizes["train"], counts.astype(float), counts)
        k_val = _apportion(sizes["val"], counts.astype(float), counts - k_train)
        pieces = [[], [], []]
        for m, a, b in zip(members, k_train, k_val):
            pieces[0].append(m[:a])
            pieces[1].append(m[a : a + b])
            pieces[2].append(m[a + b :])
        pieces = [np.concatenate(p) for p in pieces]
    return {part: np.sort(p) for part, p in zip(PARTS, pieces)}


def neighbour_share(t_train, t_test, within_s: float, group_train=None, group_test=None) -> float:
    """Share of test samples that have a training sample within ``within_s`` in time (same group,
    e.g. the same episode, when groups are given). 1.0 means every test sample has a neighbour in
    the training data; a blocked split gives about 0 (only the samples at the block boundary)."""
    t_train = np.asarray(t_train, dtype=float)
    t_test = np.asarray(t_test, dtype=float)
    if t_test.size == 0 or t_train.size == 0:
        return float("nan")
    g_tr = np.zeros(t_train.size) if group_train is None else np.asarray(group_train, dtype=float)
    g_te = np.zeros(t_test.size) if group_test is None else np.asarray(group_test, dtype=float)
    near = np.zeros(t_test.size, dtype=bool)
    for g in np.unique(g_te):
        tr = np.sort(t_train[g_tr == g])
        te_idx = np.flatnonzero(g_te == g)
        if tr.size == 0:
            continue
        te = t_test[te_idx]
        k = np.searchsorted(tr, te)
        left = np.abs(te - tr[np.clip(k - 1, 0, tr.size - 1)])
        right = np.abs(tr[np.clip(k, 0, tr.size - 1)] - te)
        near[te_idx] = np.minimum(left, right) <= within_s * (1 + 1e-9)
    return float(near.mean())
