"""Claims on the network: the grid search's size and resolution, and the test accuracy (Sec. III,
Fig. 6)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from boostnet.text import plural

from ..render import md_text
from .base import (
    DIFFERS,
    NOT_REPRODUCED,
    PAPER,
    REPRODUCED,
    SETUP,
    Claim,
    ClaimRow,
    Context,
    fmt_num,
    scale_note,
)


def neighbours_text(cx: Context) -> str:
    """The split's method and how many test samples sit one sample period from a training one."""
    sm = getattr(cx.art, "split_meta", None) or {}
    share, dt = sm.get("test_with_train_neighbour_share"), sm.get("neighbour_within_s")
    if share is None or dt is None:
        return ""
    return (
        f"{md_text(sm.get('method', 'random'))} split: {fmt_num(100 * float(share))} % of the test samples have a "
        f"training sample {fmt_num(1e6 * float(dt), 0)} µs away (split.method=blocked tests on a later stretch)"
    )


def c_hidden(cx: Context) -> Claim:
    sel = cx.art.selected
    h = int(sel["hidden"])
    ok = h == PAPER["hidden"]
    res = cx.art.search
    by = sel.get("select_by", "br")
    sub = res[res["model"] == by]
    means = sub.groupby("hidden")["val_accuracy"].mean()
    bits = [f"rule '{md_text(sel.get('rule', '?'))}' on the {md_text(by)} validation curve"]
    if "best_hidden" in sel:
        bits.append(f"best mean at {md_text(sel['best_hidden'])} neurons")
    if h in means.index:
        bits.append(f"{fmt_num(100 * means[h], 2)} % at {h}")
    grid = sorted(int(x) for x in sub["hidden"].unique()) if len(sub) else []
    row = ClaimRow(
        key="hidden",
        claim=f"Grid search selects {PAPER['hidden']} hidden neurons",
        source="Sec. III",
        paper=str(PAPER["hidden"]),
        criterion="equal",
    )
    if grid and PAPER["hidden"] not in grid and not ok:  # CONFIG_FIXED: no run of this grid selects it
        return replace(row, criterion="equal (a setting where the grid lacks it)").verdict(
            SETUP,
            measured=str(h),
            reason=f"the searched grid ({', '.join(map(str, grid))} neurons: search.hidden{scale_note(cx, ', ', '')}) does not hold "
            f"{PAPER['hidden']}, so no run could select it; " + "; ".join(bits),
            numbers={"measured": h},
        )
    if PAPER["hidden"] in means.index:
        bits.append(f"{fmt_num(100 * means[PAPER['hidden']], 2)} % at {PAPER['hidden']}")
    return row.verdict(
        REPRODUCED if ok else DIFFERS,
        measured=str(h),
        reason="; ".join(bits) if not ok else "",
        numbers={"measured": h},
    )


def c_search_resolves(cx: Context) -> Claim:
    """Does the grid search tell hidden sizes apart? Range of the per-size mean validation accuracy
    against the spread over seeds (median per-size standard deviation)."""
    claim, src, paper = "The grid search tells hidden sizes apart", "Sec. III", "15 neurons chosen by it"
    k = float(cx.tol["search_resolution_k"])
    crit = f"range of the per-size mean validation accuracy > {fmt_num(k, 0)} × the median sd over seeds"
    df, sel = cx.art.search, cx.art.selected
    model = sel.get("select_by", "br")
    d = df[df["model"] == model] if "model" in df.columns else df.iloc[0:0]
    g = d.groupby("hidden")["val_accuracy"]
    means, sds = g.mean(), g.std(ddof=1)
    row = ClaimRow(key="search_resolves", claim=claim, source=src, paper=paper, criterion=crit)
    if len(means) < 2 or d["seed"].nunique() < 2 or not np.isfinite(sds).any():
        return row.missing("fewer than two sizes or one seed per size")
    spread = float(np.nanmedian(sds.to_numpy()))
    rng = float(means.max() - means.min())
    ok = rng > k * spread
    meas = (
        f"{model}: mean validation accuracy {fmt_num(100 * means.min(), 2)}–{fmt_num(100 * means.max(), 2)} % over "
        f"{plural(len(means), 'size')} (range {fmt_num(100 * rng, 2)} pt); median sd over seeds {fmt_num(100 * spread, 2)} pt"
    )
    h = sel.get("hidden")
    reason = (
        f"best mean at {md_text(int(means.idxmax()))} neurons; rule '{md_text(sel.get('rule', '?'))}' selects {md_text(h)}"
        + ("" if ok else ": the curve is flat within the seed spread, so the selection is noise")
    )
    return row.verdict(
        REPRODUCED if ok else NOT_REPRODUCED,
        measured=meas,
        reason=reason,
        numbers={"measured": rng / spread if spread > 0 else float("inf")},
    )


def c_accuracy(cx: Context) -> Claim:
    br = cx.art.train.get("br")
    tol = cx.tol["accuracy_pt"]
    lo, hi = PAPER["accuracy_fig_pct"] - tol, PAPER["accuracy_fig_pct"] + tol
    crit = f"test accuracy in [{fmt_num(lo)}, {fmt_num(hi)}] % (Fig. 6's {fmt_num(PAPER['accuracy_fig_pct'])} % ± {fmt_num(tol)} pt)"
    paper = f"≈ {fmt_num(PAPER['accuracy_pct'], 0)} % ({fmt_num(PAPER['accuracy_fig_pct'])} % in Fig. 6)"
    if br is None:
        return ClaimRow(
            key="accuracy",
            claim="Accuracy of the BR network",
            source="abstract, Sec. III",
            paper=paper,
            criterion=crit,
        ).missing("train/br was not produced")
    acc = 100.0 * float(br["test_accuracy"])
    verdict = REPRODUCED if lo <= acc <= hi else (DIFFERS if acc > hi else NOT_REPRODUCED)
    extra = []
    train_acc = 100.0 * float(br.get("train_accuracy", float("nan")))
    if verdict == DIFFERS:  # better than the paper: say what the data shows about why
        extra.append(
            f"the network also fits {fmt_num(train_acc, 2)} % of its training split: here the expert's "
            "decisions are (nearly) a deterministic function of the inputs, while the paper's 825 "
            "false positives and 0 false negatives say its labels were not"
        )
    mlp = cx.art.train.get("mlp")
    if mlp is not None:
        extra.append(f"MLP baseline: {fmt_num(100 * float(mlp['test_accuracy']), 2)} %")
    extra.append("paper's figure is over all data, this is the held-out test split")
    return ClaimRow(
        key="accuracy",
        claim=f"Accuracy of the BR network ≈ {fmt_num(PAPER['accuracy_pct'], 0)} %",
        source="abstract, Sec. III, Fig. 6",
        paper=paper,
        criterion=crit,
    ).verdict(
        verdict,
        measured=f"{fmt_num(acc, 2)} % (hidden {md_text(br.get('hidden', '?'))})",
        reason="; ".join(extra),
        numbers={"measured": acc},
    )
