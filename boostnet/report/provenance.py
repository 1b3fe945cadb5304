"""Provenance of the report's claims: what was imported, what is cross-checked, what vouches for
the benchmark results.

Lineage guards against accidents (a stale, half-written, edited or mismatched artifact), not
against a forger with write access to the data folder: anyone who can edit a file can recompute
its hashes with lineage's own functions. Within that, the report

- marks every claim that rests on an imported stage (``python -m boostnet.pipeline.lineage adopt``:
  the pipeline did not make it, nothing recorded vouches for how it was made), directly or through
  a stage that read it, and lists the imported stages;
- recomputes or cross-checks the numbers that other artifacts determine: the BR network's test
  accuracy against the confusion matrix the report prints (which must count the test split), the
  class balance and row count against the samples;
- reads ``<reports_dir>/bench.json`` and ``decision_cost.json`` only with the record ``make bench``
  writes beside them (``<name>.meta.json``: the file's hash), and records their hash in the report.

Hooked in at one place, :func:`apply`, after the claims are computed (``build.build_report``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import artifact_io

#: the stages each claim's numbers come from (a claim not named here: evaluate)
CLAIM_STAGES = {
    "dataset_rows": ("simulate",),
    "class_balance": ("simulate",),
    "split": ("split",),
    "hidden": ("search",),
    "search_resolves": ("search",),
    "accuracy": ("train",),
    "computation": ("train", "cost"),
}
NOT_MEASURED = "not measured"


# --- the benchmark results' record ------------------------------------------------------------
def meta_path(path: Path) -> Path:
    path = Path(path)
    return path.with_name(path.stem + ".meta.json")


def _sha(name: str, data: bytes) -> str:
    from ..pipeline.lineage import content_sha256

    return content_sha256(name, data)


def write_vouched_json(doc: dict, path) -> Path:
    """Write ``doc`` to ``path`` and its record (``<stem>.meta.json``: the file's hash) after it."""
    path = Path(path)
    artifact_io.write_json(doc, path)
    data = path.read_bytes()
    artifact_io.write_json(
        {"file": path.name, "sha256": _sha(path.name, data), "bytes": len(data)}, meta_path(path)
    )
    return path


MAX_BENCH_BYTES = 16 << 20  # make bench writes some kB


def read_vouched_json(path) -> tuple[dict | None, str | None, str | None]:
    """(document, sha256, problem) of an optional vouched JSON file: (None, None, None) when absent;
    (None, None, why) when it is there but its record is missing or does not match (edited)."""
    path = Path(path)
    if not path.is_file():
        return None, None, None
    rec = meta_path(path)
    try:
        if path.is_symlink() or path.stat().st_size > MAX_BENCH_BYTES:
            return None, None, f"{path.name} is a link or larger than {MAX_BENCH_BYTES} bytes"
        data = path.read_bytes()
        if not rec.is_file():
            return None, None, f"no {rec.name} vouches for {path.name} (re-run make bench)"
        meta = json.loads(rec.read_bytes())
        sha = _sha(path.name, data)
        if not isinstance(meta, dict) or meta.get("sha256") != sha:
            return None, None, f"{path.name} was edited after make bench wrote it (its hash ≠ {rec.name})"
        doc = json.loads(data)
    except (OSError, ValueError, RecursionError) as exc:
        return None, None, f"{path.name} unreadable ({type(exc).__name__})"
    if not isinstance(doc, dict):
        return None, None, f"{path.name} is not a JSON object"
    return doc, sha, None


# --- imported stages --------------------------------------------------------------------------
def imported_stages(metas: dict) -> dict[str, list[str]]:
    """{stage: the imported stages it rests on (itself or upstream, sorted)} for the metas read."""
    memo: dict[str, set] = {}

    def rests(s, seen=()):
        if s in memo:
            return memo[s]
        m = metas.get(s) or {}
        out = {s} if m.get("imported") else set()
        for u in m.get("upstream") or {}:
            if u in metas and u not in seen:
                out |= rests(u, (*seen, s))
        memo[s] = out
        return out

    return {s: sorted(rests(s)) for s in metas}


def _stages_of(claim) -> tuple[str, ...]:
    return CLAIM_STAGES.get(claim.key, ("evaluate",))


def _mark(claim, why: str) -> None:
    claim.reason = f"⚠ {why}" + (f"; {claim.reason}" if claim.reason else "")


def _refuse(claim, why: str) -> None:
    """The claim's number disagrees with what the other artifacts say: no verdict from it."""
    claim.verdict = NOT_MEASURED
    _mark(claim, why)


# --- cross-checks -----------------------------------------------------------------------------
def _pct(x) -> str:
    return f"{100 * x:.2f} %"


def check_accuracy(art) -> str | None:
    """Why the BR network's test_accuracy cannot be believed, or None: it must equal the accuracy of
    the confusion matrix the report prints, which must count the test split's samples."""
    t = (art.train or {}).get("br")
    if not t:
        return None
    acc = float(t["test_accuracy"])
    cm = np.asarray(t["confusion_matrix"], dtype=float)
    if cm.shape != (2, 2) or not cm.sum() or not math.isfinite(acc):
        return "train/br/metrics.json has no usable confusion matrix to check test_accuracy against"
    cm_acc = float(np.trace(cm) / cm.sum())
    if abs(cm_acc - acc) > 1e-9:
        return (
            f"train/br/metrics.json's test_accuracy {_pct(acc)} ≠ its confusion matrix's {_pct(cm_acc)}: "
            "the artifacts disagree, no verdict"
        )
    test = (art.splits or {}).get("test")
    if test is not None and len(test) and int(cm.sum()) != len(test):
        return (
            f"train/br/metrics.json's confusion matrix counts {int(cm.sum())} samples, the test split has "
            f"{len(test)}: the artifacts disagree, no verdict"
        )
    return None


def check_samples(art) -> str | None:
    """Why simulate/meta.json's row count or class balance cannot be believed, or None."""
    s, m = art.samples, art.simulate_meta
    rpc = m.get("rows_per_class") or {}
    n1 = int(s["s_opt"].sum())
    if (
        int(m.get("rows", -1)) != len(s)
        or int(rpc.get("1", -1)) != n1
        or int(rpc.get("0", -1)) != len(s) - n1
    ):
        return (
            f"simulate/meta.json's rows / rows_per_class ≠ samples.parquet's ({len(s)} rows, {n1} switch ON): "
            "the artifacts disagree, no verdict"
        )
    return None


def check_computation(claim, art, horizon: int) -> None:
    """The computation claim where it rests on bench.json (no cost stage ran): its flag (cheaper in C)
    and the side-by-side time ratio it shows come from the same file; they must agree, and
    bench.json must be the one make bench wrote."""
    from .claims import bench_decision_cost

    if getattr(art, "cost", None) is not None:
        return  # the claim rests on the cost stage (lineage vouches for it), not on bench.json
    problem = getattr(art, "bench_problem", None)
    if problem:
        claim.verdict = NOT_MEASURED
        claim.reason = f"⚠ {problem}"
        return
    b = bench_decision_cost(art.bench, horizon)
    if b is None or not b["c_ann_us"]:
        return
    per_call = b["c_mpc_us"] / b["c_ann_us"]  # MPC/ANN from the per-decision C times
    ratios = [v for k, v in b["ratios"].items() if "C" in str(k).split() and v is not None]
    if not ratios:
        return
    if any((r > 1) != (per_call > 1) for r in ratios):
        _refuse(
            claim,
            f"bench.json disagrees with itself: per-call C times give MPC/ANN ×{per_call:.2f}, the "
            f"side-by-side ratio ×{ratios[0]:.2f}; no verdict",
        )


# --- the hook ---------------------------------------------------------------------------------
def apply(claims: list, art, horizon: int = 1) -> list[str]:
    """Mark and cross-check ``claims`` in place; the report's provenance lines (imported stages,
    the benchmark files' record)."""
    metas = dict(getattr(art.inputs, "metas", {}) or {})
    rests = imported_stages(metas)
    acc_problem, sample_problem = check_accuracy(art), check_samples(art)
    for c in claims:
        if c.key == "accuracy" and acc_problem:
            _refuse(c, acc_problem)
        if c.key in ("dataset_rows", "class_balance") and sample_problem:
            _refuse(c, sample_problem)
        if c.key == "computation":
            check_computation(c, art, horizon)
        imp = sorted({i for s in _stages_of(c) for i in rests.get(s, [])})
        if imp:
            _mark(c, f"rests on imported {', '.join(imp)} (adopted: not made by this pipeline)")
            c.measured = f"{c.measured} (imported)"
    lines = []
    for s in sorted(s for s, m in metas.items() if m.get("imported")):
        src = metas[s].get("source") or "no source given"
        lines.append(f"{s} is imported (lineage adopt; source: {src}): the claims resting on it are marked ⚠")
    for name, sha in sorted((getattr(art, "vouched", None) or {}).items()):
        lines.append(f"{name}: sha256 {sha} (vouched by {meta_path(Path(name)).name})")
    if getattr(art, "bench_problem", None):
        lines.append(f"bench.json left out: {art.bench_problem}")
    return lines
