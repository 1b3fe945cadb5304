"""Claims on the data set: its size, its class balance and the split's shares (Sec. III, Fig. 5)."""

from __future__ import annotations

import numpy as np

from .base import (
    DIFFERS,
    NOT_MEASURED,
    PAPER,
    REPRODUCED,
    SETUP,
    Claim,
    ClaimRow,
    Context,
    fmt_num,
    paper_cm_numbers,
    scale_note,
)
from .network import neighbours_text


def episode_count(simulate_meta: dict) -> int:
    """How many episodes of the training scenario a dataset=paper simulate stage drew
    (``simulate.episodes``; meta.json lists them under ``episodes`` when more than one)."""
    cfg = simulate_meta.get("config") or {}
    if (cfg.get("dataset") or {}).get("name", "paper") != "paper":
        return 1
    return max(1, len(simulate_meta.get("episodes") or ()))


def sample_stride(simulate_meta: dict) -> int:
    """Every how many switching periods a sample was kept (``simulate.stride``; 1 where unrecorded)."""
    return int(((simulate_meta.get("config") or {}).get("simulate") or {}).get("stride", 1))


def expected_rows(cx: Context) -> int | None:
    """The number of samples the configuration gives (dataset=paper: one per switching period of each
    training episode and its initial state, every ``simulate.stride``-th kept), or None where it
    cannot say (dataset=general)."""
    m = cx.art.simulate_meta
    cfg = m.get("config") or {}
    dur = (m.get("scenario") or {}).get("duration_s")
    fs = cx.plant.get("fs_hz")
    if (cfg.get("dataset") or {}).get("name", "paper") != "paper" or dur is None or not fs:
        return None
    return episode_count(m) * len(range(0, int(round(float(dur) * float(fs))) + 1, sample_stride(m)))


def c_rows(cx: Context) -> Claim:
    """``setup`` (CONFIG_FIXED): the row count is the configured episode's; it is checked against it."""
    p = paper_cm_numbers()
    rows = int(cx.art.simulate_meta["rows"])
    dur = (cx.art.simulate_meta.get("scenario") or {}).get("duration_s")
    fs = cx.plant.get("fs_hz", float("nan"))
    want = expected_rows(cx)
    claim = f"Data set of {fmt_num(p['total'], 0)} MPC decisions"
    crit = "a setting: the training episode's periods + 1 (equal to the paper's or not)"
    nums = {"measured": rows}
    k = episode_count(cx.art.simulate_meta)
    stride = sample_stride(cx.art.simulate_meta)
    if k > 1 or stride > 1:
        crit = (
            f"a setting: each training episode's periods + 1 ({k} episode{'s' if k > 1 else ''}, one sample "
            f"in {stride} kept; equal to the paper's or not)"
        )
    if want is not None and rows != want:
        eps = f"{k} × {fmt_num(dur, 3, 's')} episodes" if k > 1 else f"{fmt_num(dur, 3, 's')} episode"
        verdict, why = (
            NOT_MEASURED,
            f"{fmt_num(rows, 0)} samples, but {'' if k > 1 else 'a '}{eps} at {fmt_num(fs / 1e3, 0, 'kHz')} "
            f"gives {fmt_num(want, 0)}: the data set is not the configured one",
        )
    else:
        at = f"at {fmt_num(fs / 1e3, 0, 'kHz')}{scale_note(cx)}"
        if dur is None:
            how = f"the configured episodes{scale_note(cx)}"
        elif k > 1:
            how = f"the {k} training episodes of {fmt_num(dur, 3, 's')} each {at}"
        else:
            how = f"the {fmt_num(dur, 3, 's')} training episode {at}"
        same = "the paper's" if rows == p["total"] else f"not the paper's {fmt_num(p['total'], 0)}"
        verdict, why = SETUP, f"{how} {'give' if k > 1 else 'gives'} {fmt_num(rows, 0)} samples, {same}"
    return ClaimRow(
        key="dataset_rows",
        claim=claim,
        source="Fig. 6 (sum of the matrix)",
        paper=fmt_num(p["total"], 0),
        criterion=crit,
    ).verdict(verdict, measured=fmt_num(rows, 0), reason=why, numbers=nums)


def c_balance(cx: Context) -> Claim:
    p = paper_cm_numbers()
    rpc = cx.art.simulate_meta["rows_per_class"]
    n0, n1 = int(rpc.get("0", 0)), int(rpc.get("1", 0))
    on = 100.0 * n1 / max(n0 + n1, 1)
    minority_paper = min(p["class0_pct"], p["class1_pct"])
    minority = min(on, 100.0 - on)
    tol = cx.tol["class_share_pt"]
    ok = abs(minority - minority_paper) <= tol
    vref = float(np.median(cx.art.samples["vref_v"]))
    vin = (
        float(np.median(cx.art.samples["vin_v"]))
        if "vin_v" in cx.art.samples
        else float(cx.plant.get("vin_v", np.nan))
    )
    duty = 100.0 * (1.0 - vin / vref)
    reason = (
        f"the paper's classes are unnamed; here the minority class is switch "
        f"{'ON' if on <= 50 else 'OFF'} ({fmt_num(minority)} %), as the steady-state duty "
        f"1 − Vin/Vref = {fmt_num(duty)} % predicts"
    )
    return ClaimRow(
        key="class_balance",
        claim="Class imbalance of the data set",
        source="Fig. 6",
        paper=f"{fmt_num(p['class0_pct'])} % / {fmt_num(p['class1_pct'])} %",
        criterion=f"minority share within ±{fmt_num(tol)} pt",
    ).verdict(
        REPRODUCED if ok else DIFFERS,
        measured=f"switch ON {fmt_num(on)} %, OFF {fmt_num(100 - on)} %",
        reason=reason,
        numbers={"measured": on},
    )


def c_split(cx: Context) -> Claim:
    """``setup`` (CONFIG_FIXED): the shares are split.*'s fractions; checked against them."""
    sizes = {k: len(v) for k, v in cx.art.splits.items()}
    n = sum(sizes.values())
    pct = {k: 100.0 * v / max(n, 1) for k, v in sizes.items()}
    tol = cx.tol["split_pt"]
    dev = max(abs(pct[k] - PAPER["split_pct"][k]) for k in PAPER["split_pct"])
    ok = dev <= tol
    order = ("train", "test", "val")
    paper = " / ".join(f"{fmt_num(PAPER['split_pct'][k], 0)}" for k in order) + " %"
    meas = " / ".join(f"{fmt_num(pct[k])}" for k in order) + " %"
    frac = (getattr(cx.art, "split_meta", None) or {}).get("fractions") or {}
    conf = {k: 100.0 * float(frac[k]) for k in order if isinstance(frac.get(k), (int, float))}
    verdict, what = SETUP, "the paper's fractions" if ok else "not the paper's fractions"
    if len(conf) == 3 and max(abs(pct[k] - conf[k]) for k in order) > tol:
        verdict = NOT_MEASURED
        what = (
            "but split.* configures "
            + " / ".join(fmt_num(conf[k]) for k in order)
            + " %: not the configured split"
        )
    return ClaimRow(
        key="split",
        claim="Random split train / test / validation",
        source="Sec. III, Fig. 5",
        paper=paper,
        criterion=f"a setting: split.* (the paper's within ±{fmt_num(tol)} pt or not)",
    ).verdict(
        verdict,
        measured=meas,
        reason="; ".join(x for x in (what, neighbours_text(cx)) if x),
        numbers={"measured": pct["train"]},
    )
