"""split: train/val/test parts of ``simulate/samples.parquet``: random (seeded, optionally stratified) or blocked.

Writes ``split/{train,val,test}.parquet`` (``split.method``; the samples' columns, rows in time
order), ``split/alt/`` (the same parts by the other method, random <-> blocked) and
``split/meta.json`` (deterministic; for each, the share of test samples with a training sample
one sample period away).
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

import boostnet
from boostnet import artifact_io
from boostnet.errors import within
from boostnet.learning.split import check_fractions, neighbour_share, split_indices

from . import settings
from .config import experiment_config
from .lineage import StageRun
from .paths import data_dir


def neighbours(df, idx) -> dict:
    """How many test samples have a training sample one sample period away (per episode)."""
    group = df["episode"].to_numpy() if "episode" in df.columns else None
    t = df["t_s"].to_numpy()
    dt = float(np.median(np.diff(t))) if len(t) > 1 else float("nan")
    tr, te = idx["train"], idx["test"]
    share = neighbour_share(
        t[tr], t[te], dt, None if group is None else group[tr], None if group is None else group[te]
    )
    return {"neighbour_within_s": dt, "test_with_train_neighbour_share": share}


def run(cfg) -> dict:
    st = settings.load(cfg)
    seed = st.seed
    with within("split"):
        fractions = check_fractions(asdict(st.split))
    stratify = st.split.stratify
    stage = StageRun(cfg, "split")
    df = stage.parquet("simulate/samples.parquet", "simulate", artifact_io.SAMPLE_COLUMNS)
    with within("split"):  # a part that would be empty
        idx = split_indices(
            len(df), fractions, seed, df["s_opt"].to_numpy() if stratify else None, method=st.split.method
        )
    parts = {p: df.iloc[i].reset_index(drop=True) for p, i in idx.items()}
    # The other method too (split/alt/): the train stage fits on it once, so the report can show
    # what a random split of a time series adds to the test accuracy.
    alt_method = "blocked" if st.split.method == "random" else "random"
    alt_idx = split_indices(len(df), fractions, seed, None, method=alt_method)
    alt_parts = {p: df.iloc[i].reset_index(drop=True) for p, i in alt_idx.items()}
    meta = {
        "stage": "split",
        "boostnet_version": boostnet.__version__,
        "seed": seed,
        "config": experiment_config(cfg),
        "fractions": fractions,
        "stratify": stratify,
        "method": st.split.method,
        **neighbours(df, idx),
        "source_sha256": stage.read_hashes["simulate/samples.parquet"],
        "rows": {p: len(d) for p, d in parts.items()},
        "switch_on_share": {p: float(d["s_opt"].mean()) for p, d in parts.items()},
        "order": "each part keeps the samples' row (time) order",
        "alt": {
            "method": alt_method,
            "rows": {p: len(d) for p, d in alt_parts.items()},
            **neighbours(df, alt_idx),
        },
    }
    with stage:
        for p, d in parts.items():
            artifact_io.write_parquet(d, stage.out() / f"{p}.parquet")
        for p, d in alt_parts.items():
            artifact_io.write_parquet(d, stage.out("alt") / f"{p}.parquet")
        meta = stage.commit(meta)
    out = data_dir(cfg) / "split"
    print("split: " + ", ".join(f"{p} {n}" for p, n in meta["rows"].items()) + f" rows -> {out}")
    return meta
