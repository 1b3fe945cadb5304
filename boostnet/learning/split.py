"""Random train/validation/test split of the logged samples (optionally stratified by class).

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


def split_indices(n: int, fractions: dict, seed: int, labels=None) -> dict[str, np.ndarray]:
    """Sorted row indices of each part. ``labels`` given: stratify by them."""
    fr = check_fractions(fractions)
    sizes = part_sizes(n, fr)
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
