"""Loading the pipeline's artifacts for the report: every read goes through ``boostnet.artifact_io``.

A missing or malformed artifact raises ``MissingArtifactError`` naming the stage that makes it.
Optional inputs (``evaluate/paper_literal.json``, ``cost/decision_cost.json``, ``<reports_dir>/bench.json``,
``bench.md`` and ``mpc_decision_cost*.png``) are ``None`` / empty when absent.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .. import artifact_io
from ..errors import MissingArtifactError

SAMPLES = artifact_io.SAMPLE_COLUMNS  # the columns every sample table carries
RESULTS = {
    "model": "str",
    "hidden": "int",
    "seed": "int",
    "val_accuracy": "float",
    "train_accuracy": "float",
    "fit_time_s": "float",
}
HISTORY = {"epoch": "int", "mse": "float", "gamma": "float"}
TRACES = {
    "controller": "str",
    "scenario": "str",
    "t_s": "float",
    "vref_v": "float",
    "vc_v": "float",
    "il_a": "float",
    "s": "float",
    "load_ohm": "float",
}
METRICS = {"controller": "str", "scenario": "str", "segment": "int", "metric": "str", "value": "float"}
TRAIN_KEYS = ("test_accuracy", "val_accuracy", "confusion_matrix")
BR_KEYS = ("gamma", "n_params", "epochs", "stop_reason")
SPLITS = ("train", "val", "test")


@dataclass
class Network:
    """A trained network as the closed loop uses it (``boostnet.network`` format)."""

    model: str
    arrays: dict
    meta: dict

    @property
    def features(self) -> list[str]:
        return list(self.meta["features"])


@dataclass
class Artifacts:
    samples: pd.DataFrame
    simulate_meta: dict
    splits: dict[str, pd.DataFrame]
    search: pd.DataFrame
    selected: dict
    train: dict[str, dict]
    history: pd.DataFrame | None
    networks: dict[str, Network]
    traces: pd.DataFrame
    metrics: pd.DataFrame
    evaluate_meta: dict
    literal: dict | None = None
    bench: dict | None = None
    bench_md: str | None = None
    decision_cost: dict | None = None  # <reports_dir>/decision_cost.json (make long: bench.expert_cost)
    cost: dict | None = None  # <data_dir>/cost/decision_cost.json: the cost stage (make all)
    extra_figures: list[Path] = field(default_factory=list)
    reports_dir: Path | None = None
    data_dir: Path | None = None
    split_meta: dict = field(default_factory=dict)
    replicates: pd.DataFrame | None = None
    closed_loop: pd.DataFrame | None = None  # search/closed_loop.parquet: every candidate in closed loop
    feature_sets: dict | None = None  # simulate/feature_sets.json: k-NN error of the labels per feature set
    inputs: object = None  # the lineage reader the artifacts came through (boostnet.pipeline.lineage)
    bench_problem: str | None = None  # why bench.json was left out (edited, unvouched), or None
    vouched: dict = field(default_factory=dict)  # {bench.json / decision_cost.json: sha256 read}


def _require_keys(d: dict, keys, path: Path, stage: str) -> dict:
    for k in keys:
        if k not in d:
            raise MissingArtifactError(path, stage, f"missing key '{k}'")
    return d


MAX_BENCH_MD_BYTES = 1_000_000  # make bench writes a few kB


def _read_bench_md(path: Path) -> str | None:
    """``bench.md`` (optional, made by ``make bench``), or None: an unreadable, oversized or
    non-UTF-8 one is left out with a warning, as the report leaves out a bad image in it."""
    import sys

    if not path.is_file():
        return None
    try:
        if path.stat().st_size > MAX_BENCH_MD_BYTES:
            raise ValueError(f"larger than {MAX_BENCH_MD_BYTES} bytes")
        return path.read_bytes().decode("utf-8")
    except (OSError, ValueError) as exc:  # UnicodeDecodeError is a ValueError
        print(
            f"warning: {path} left out of the report ({type(exc).__name__}: not a UTF-8 text file of at most "
            f"{MAX_BENCH_MD_BYTES} bytes)",
            file=sys.stderr,
        )
        return None


def load_artifacts(data_dir, reports_dir, models=("br", "mlp"), inputs=None) -> Artifacts:
    """Everything the report needs, read through lineage and schema-checked.

    ``inputs``: the lineage reader (boostnet.pipeline.lineage.Inputs; the report stage passes one
    that also compares config). Every file is one its producer's meta.json vouches for; errors
    name the producing stage.
    """
    from ..pipeline.lineage import Inputs

    data_dir, reports_dir = Path(data_dir), Path(reports_dir)
    src = inputs if inputs is not None else Inputs(data_dir)
    samples = src.parquet("simulate/samples.parquet", "simulate", SAMPLES)
    simulate_meta = _require_keys(
        src.meta("simulate"), ("rows", "rows_per_class"), data_dir / "simulate" / "meta.json", "simulate"
    )
    splits = {k: src.parquet(f"split/{k}.parquet", "split", SAMPLES) for k in SPLITS}
    split_meta = src.meta("split")

    search = src.parquet("search/results.parquet", "search", RESULTS)
    sel_path = data_dir / "search" / "selected.json"
    selected = _require_keys(src.json("search/selected.json", "search"), ("hidden",), sel_path, "search")
    cl = "search/closed_loop.parquet"
    closed_loop = src.parquet(cl, "search") if src.has(cl, "search") else None
    fs = "simulate/feature_sets.json"
    feature_sets = src.json(fs, "simulate") if src.has(fs, "simulate") else None

    train, history = {}, None
    for m in models:
        path = data_dir / "train" / m / "metrics.json"
        keys = TRAIN_KEYS + (BR_KEYS if m == "br" else ())
        train[m] = _require_keys(src.json(f"train/{m}/metrics.json", "train"), keys, path, "train")
        if m == "br":
            history = src.parquet("train/br/history.parquet", "train", HISTORY)

    ev = data_dir / "evaluate"
    traces = src.parquet("evaluate/traces.parquet", "evaluate", TRACES)
    metrics = src.parquet("evaluate/metrics.parquet", "evaluate", METRICS)
    evaluate_meta = _require_keys(src.meta("evaluate"), ("scenarios",), ev / "meta.json", "evaluate")
    reps = "evaluate/replicates.parquet"
    replicates = src.parquet(reps, "evaluate") if src.has(reps, "evaluate") else None
    lit = "evaluate/paper_literal.json"
    literal = src.json(lit, "evaluate") if src.has(lit, "evaluate") else None
    dc = "cost/decision_cost.json"  # the cost stage's: absent where it was not run
    cost = src.json(dc, "cost") if (data_dir / "cost").is_dir() and src.has(dc, "cost") else None

    # the networks last: their loader pulls in the learning package (torch)
    networks = {m: Network(m, *src.network(f"train/{m}", "train")) for m in models}

    from .provenance import read_vouched_json

    # the benchmark results only with the record make bench wrote beside them (their hash)
    bench, bench_sha, bench_problem = read_vouched_json(reports_dir / "bench.json")
    decision_cost, dc_sha, dc_problem = read_vouched_json(reports_dir / "decision_cost.json")
    vouched = {n: h for n, h in (("bench.json", bench_sha), ("decision_cost.json", dc_sha)) if h}
    for why in (bench_problem, dc_problem):
        if why:
            import sys

            print(f"warning: {why}: left out of the report", file=sys.stderr)
    bench_md = _read_bench_md(reports_dir / "bench.md")
    extra = sorted(
        {
            p
            for d in (reports_dir, reports_dir / "figures")
            if d.is_dir()
            for p in d.glob("*decision_cost*.png")
        }
    )
    return Artifacts(
        samples=samples,
        simulate_meta=simulate_meta,
        splits=splits,
        search=search,
        selected=selected,
        closed_loop=closed_loop,
        feature_sets=feature_sets,
        train=train,
        history=history,
        networks=networks,
        traces=traces,
        metrics=metrics,
        evaluate_meta=evaluate_meta,
        literal=literal,
        bench=bench,
        bench_md=bench_md,
        decision_cost=decision_cost,
        cost=cost,
        extra_figures=extra,
        reports_dir=reports_dir,
        data_dir=data_dir,
        split_meta=split_meta,
        replicates=replicates,
        inputs=src,
        bench_problem=bench_problem,
        vouched=vouched,
    )
