"""Report section: the generalising network (issue 9), from the ``dagger`` stage's artifacts.

Shown only when ``<data_dir>/dagger/meta.json`` exists (``make general``). Reads everything through
``boostnet.artifact_io``; computes nothing that the stage did not record, except the verdicts, which use
``boostnet.learning.dagger.heldout_verdicts`` on ``dagger/heldout_metrics.parquet``.

Blocks: the data set and expert; held-out scenarios (steady-state error and settling time against
the MPC, per controller, including the 95 V-only network of the default pipeline); DAgger against
behaviour cloning per round; the feature ablation; two figures.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from boostnet.text import plural

from .figures import RC, png
from .render import Bullets, Fig, Heading, Para, Tab, md_code, md_text
from .tables import Table, num

ROUND_COLS = {"labels": "int", "val_accuracy": "float", "mpc_agreement": "float"}
NAMES = {
    "mpc": "MPC (general expert, nominal model)",
    "dagger": "DAgger network (final round)",
    "bc": "behaviour cloning, equal labels (final round)",
    "train_br": "train stage's BR network (behaviour cloning, full budget)",
    "ann_95v": "95 V-only network (default pipeline, data/train/br)",
    "mpc_95v": "MPC the 95 V network imitated (K = 10, b = 6.5 A)",
}
ORDER = ("mpc", "dagger", "bc", "train_br", "ann_95v", "mpc_95v")


def controller_names(meta: dict) -> dict:
    """NAMES, with the baseline network's folder and its expert as the dagger stage recorded them
    (dagger.baseline_network: the default pipeline's 95 V net, or e.g. make long's own)."""
    base = meta.get("baseline") or {}
    out = dict(NAMES)
    if base.get("path"):
        out["ann_95v"] = f"95 V-only network ({md_code(base['path'])}, dagger.baseline_network)"
    ex = base.get("expert") or {}
    if ex.get("cost") and ex.get("cost") != "current_reference":
        out["mpc_95v"] = (
            f"MPC the 95 V network imitated ({md_code(ex.get('name', '?'))}, cost {md_code(ex['cost'])})"
        )
    return out


TOL_PCT, SETTLE_REL = 0.5, 0.10


def load_general(data_dir, inputs=None) -> dict | None:
    """The dagger stage's artifacts (read through lineage: ``inputs``, default a reader of
    ``data_dir``), or None when the stage has not run in ``data_dir``."""
    if data_dir is None or not (Path(data_dir) / "dagger").exists():
        return None
    from boostnet.pipeline.lineage import Inputs

    src = inputs if inputs is not None else Inputs(data_dir)
    out = {"meta": src.meta("dagger"), "rounds": src.parquet("dagger/rounds.parquet", "dagger", ROUND_COLS)}
    for key, name in (
        ("ablation", "ablation.parquet"),
        ("heldout", "heldout_metrics.parquet"),
        ("traces", "heldout_traces.parquet"),
    ):
        rel = f"dagger/{name}"
        out[key] = src.parquet(rel, "dagger") if src.has(rel, "dagger") else None
    out["simulate_meta"] = src.meta("simulate") if (Path(data_dir) / "simulate").exists() else {}
    return out


def _controllers(present) -> list[str]:
    """Display order; the other replicates' networks ("dagger@1", ...) only enter the pass counts."""
    present = [c for c in present if "@" not in c]
    return [c for c in ORDER if c in present] + sorted(set(present) - set(ORDER))


def replicate_passes(verdicts: list[dict]) -> dict:
    """{method: [held-out scenarios passed by replicate 0, 1, ...]} for dagger and bc."""
    out = {}
    for m in ("dagger", "bc"):
        counts = {}
        for v in verdicts:
            c = v["controller"]
            if c == m or c.startswith(m + "@"):
                j = 0 if c == m else int(c.split("@")[1])
                counts[j] = counts.get(j, 0) + int(v["ss_ok"] and v["settle_ok"])
        out[m] = [counts[j] for j in sorted(counts)]
    return out


def deployed_source(meta: dict) -> str:
    return ((meta.get("config") or {}).get("general") or {}).get("controller_source", "train")


# ---------------------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------------------
def _kinds(sm: dict) -> str:
    """The episodes' load kinds (DC-microgrid episodes, issue 20), "" when all are resistors."""
    k = sm.get("episode_kinds") or {}
    if not (k.get("cpl") or k.get("pulsed")):
        return ""
    rng = sm.get("episode_ranges") or {}
    top = (rng.get("constant_power_max_w") or [0, 0])[1]
    return (
        f"; {plural(k.get('cpl', 0), 'episode')} draw{'s' if k.get('cpl', 0) == 1 else ''} them as constant-power loads and {k.get('pulsed', 0)} add{'s' if k.get('pulsed', 0) == 1 else ''} "
        f"constant-power pulses (5 ms every 50 ms) to the resistors, up to {num(top, 0)} W"
    )


def dataset_table(g: dict) -> Table:
    sm = g["simulate_meta"]
    spec = sm.get("dataset") or (g["meta"].get("config") or {}).get("dataset") or {}
    ex = (sm.get("config") or {}).get("expert") or {}
    rng = sm.get("episode_ranges") or {}

    def span(k, nd=1, scale=1.0):
        v = rng.get(k)
        return f"{num(v[0], nd, scale)} … {num(v[1], nd, scale)}" if v else "–"

    rows = [
        [
            "episodes × length",
            (
                f"{spec.get('episodes', '?')} × {num(spec.get('duration_s'), 3)} s, every "
                f"{spec.get('stride', '?')}th sample kept, one batched simulate call"
            ),
        ],
        [
            "samples (labels)",
            f"{sm.get('rows', '?')} (switch ON {num(100 * int(sm.get('rows_per_class', {}).get('1', 0)) / max(int(sm.get('rows', 1)), 1), 1)} %)",
        ],
        [
            "Vref (V)",
            (
                f"{spec.get('vref_v')} in {spec.get('vref_levels')} steps per episode; realised "
                + (
                    f"{num(rng['vref_min_v'][0], 1)} … {num(rng['vref_max_v'][1], 1)}"
                    if "vref_min_v" in rng
                    else "–"
                )
            ),
        ],
        ["Vin (V)", f"{spec.get('vin_v')} / {span('vin_v')}"],
        [
            "load (W)",
            f"{spec.get('load_w')} in {spec.get('load_levels')} steps per episode; largest realised {span('power_max_w', 0)}"
            + _kinds(sm),
        ],
        [
            "L, C (true, per episode)",
            f"±{num(100 * float(spec.get('lc_spread', 0)), 0)} % of nominal: L {span('l_h', 2, 1e3)} mH, C {span('c_f', 0, 1e3)} mF",
        ],
        [
            "labels",
            (
                f"expert with the episode's {'true plant' if spec.get('label_model') == 'true_plant' else 'nominal model'}; "
                f"true vs nominal labels differ on "
                f"{num(100 * float(sm.get('label_disagreement_true_vs_nominal', math.nan)), 2)} % of the states"
            ),
        ],
        [
            "expert",
            (
                f"{ex.get('cost', '?')}, N = {ex.get('horizon', '?')}, K = {ex.get('k_a_per_v', '?')} A/V, "
                f"I_max = {ex.get('i_max_a', '?')} A, load feed-forward {ex.get('load_feedforward', '?')}"
            ),
        ],
        [
            "network inputs",
            ", ".join(md_code(f) for f in g["meta"].get("features", []))
            + f"; hidden {md_text(g['meta'].get('hidden'))} ({md_text(g['meta'].get('hidden_source'))})",
        ],
    ]
    return Table(
        ["quantity", "value"], rows, ["l", "l"], "The generalising data set (simulate, dataset=general)."
    )


def heldout_tables(g: dict) -> tuple[list[Table], list[dict]]:
    from ..learning.dagger import heldout_verdicts

    m = g["heldout"]
    verdicts = heldout_verdicts(m, "mpc", TOL_PCT, SETTLE_REL)
    by = {(v["controller"], v["scenario"]): v for v in verdicts}
    ctls = _controllers(list(dict.fromkeys(m["controller"])))
    scs = list(dict.fromkeys(m["scenario"]))
    rows, marks = [], []
    for s in scs:
        row = [md_text(s)]
        for c in ctls:
            v = by.get((c, s))
            if v is None:
                row.append("–")
                continue
            ok = v["ss_ok"] and v["settle_ok"]
            tag = "✓" if ok else ("✗ ss" if not v["ss_ok"] else "✗ settling")
            row.append(f"{num(v['max_ss_err_pct'], 3)} % {tag}")
        rows.append(row)
        marks.append("")
    t1 = Table(
        ["scenario"] + [md_text(c) for c in ctls],
        rows,
        caption=(
            f"Held-out scenarios: largest steady-state error over the segments (|mean error| over the last window, "
            f"% of Vref). ✓: every segment within {TOL_PCT} % and settling (2 % band) within {int(100 * SETTLE_REL)} % "
            "of the MPC's (where the MPC never leaves the band, the network must not either); ✗ ss / ✗ settling say "
            "which criterion failed."
        ),
    )
    wide = (
        m.set_index(["controller", "scenario", "segment", "metric"])["value"].unstack("metric").reset_index()
    )
    rows2 = []
    for s in scs:
        ref = wide[(wide["controller"] == "mpc") & (wide["scenario"] == s)].set_index("segment")
        for seg in sorted(wide.loc[wide["scenario"] == s, "segment"].unique()):
            row = [f"{md_text(s)} / {int(seg)}", num(ref.loc[seg, "vref_v"], 0) if seg in ref.index else "–"]
            for c in ctls:
                w = wide[(wide["controller"] == c) & (wide["scenario"] == s) & (wide["segment"] == seg)]
                if not len(w):
                    row.append("–")
                    continue
                ts = float(w["settling_time_s"].iloc[0])
                ag = (
                    float(w["mpc_agreement"].iloc[0])
                    if "mpc_agreement" in w and np.isfinite(w["mpc_agreement"].iloc[0])
                    else math.nan
                )
                cell = "never" if not np.isfinite(ts) else f"{num(1e3 * ts, 1)}"
                if np.isfinite(ag):
                    cell += f" ({num(100 * ag, 1)} %)"
                row.append(cell)
            rows2.append(row)
    t2 = Table(
        ["scenario / segment", "Vref (V)"] + [md_text(c) for c in ctls],
        rows2,
        caption=(
            "Settling time (ms, 2 % band) per segment of each held-out scenario; in brackets the networks' "
            "decision agreement with the MPC along their own trajectory (mpc_agreement)."
        ),
    )
    return [t1, t2], verdicts


def rounds_summary(r: pd.DataFrame) -> pd.DataFrame:
    cols = [
        "labels",
        "val_accuracy",
        "test_accuracy",
        "mpc_agreement",
        "cl_match_share",
        "cl_ss_gap_mean_pct",
        "cl_ss_gap_max_pct",
        "cl_within_0p5_share",
        "cl_iae_ratio",
        "cl_diverged",
    ]
    cols = [c for c in cols if c in r]
    g = r.groupby(["method", "round"])[cols]
    mean, sd = g.mean(), g.std(ddof=1)
    mean.columns = [f"{c}_mean" for c in cols]
    sd.columns = [f"{c}_sd" for c in cols]
    return pd.concat([mean, sd], axis=1).reset_index()


def rounds_table(g: dict) -> Table:
    r = g["rounds"]
    n_rep = int(r["replicate"].nunique()) if "replicate" in r else 1
    s = rounds_summary(r)

    def cell(row, k, nd, scale=1.0):
        m, sd = row[f"{k}_mean"], row.get(f"{k}_sd", math.nan)
        return num(m, nd, scale) + (f" ± {num(sd, nd, scale)}" if n_rep > 1 and np.isfinite(sd) else "")

    rows = []
    for rnd in sorted(s["round"].unique()):
        for m in ("dagger", "bc"):
            row = s[(s["method"] == m) & (s["round"] == rnd)]
            if not len(row):
                continue
            row = row.iloc[0]
            rows.append(
                [
                    str(int(rnd)),
                    m,
                    num(row["labels_mean"], 0),
                    cell(row, "val_accuracy", 2, 100),
                    cell(row, "mpc_agreement", 1, 100),
                    cell(row, "cl_match_share", 1, 100),
                    cell(row, "cl_ss_gap_mean_pct", 3),
                    cell(row, "cl_ss_gap_max_pct", 2),
                    cell(row, "cl_iae_ratio", 3),
                    num(row["cl_diverged_mean"], 1),
                ]
            )
    ref = (g["meta"].get("expert_reference") or {}).get("0") or {}
    cap = (
        f"DAgger against behaviour cloning with the same number of labels, per round "
        f"({'mean ± sd over ' + str(n_rep) + ' replicates (seeds)' if n_rep > 1 else 'one replicate'}). "
        "Closed loop on fixed validation episodes (never trained on): agreement = share of steps where the "
        "network's decision equals the expert's at the same state; match = share of the segments the expert "
        "ends within 0.5 % of Vref that the network ends within 0.5 % too (the expert manages "
        f"{num(100 * float(ref.get('cl_within_0p5_share', math.nan)), 1)} % of all segments); gap = "
        "|steady-state error of the network − the expert's| per segment, % of Vref; IAE ratio = network / expert."
    )
    return Table(
        [
            "round",
            "method",
            "labels",
            "val acc (%)",
            "agreement (%)",
            "match (%)",
            "gap mean (%)",
            "gap max (%)",
            "IAE ratio",
            "diverged",
        ],
        rows,
        ["r", "l"] + ["r"] * 8,
        cap,
    )


def ablation_table(g: dict) -> Table:
    a = g["ablation"]
    rows = []
    for r in a.itertuples(index=False):
        rows.append(
            [
                md_text(str(r.features).replace("+", ", ")),
                str(r.n_inputs),
                num(100 * r.val_accuracy, 2),
                num(100 * r.mpc_agreement, 1),
                num(100 * r.cl_match_share, 1),
                num(r.cl_ss_gap_mean_pct, 3),
                num(r.cl_ss_gap_max_pct, 2),
                num(r.cl_ss_err_mean_pct, 3),
                str(int(r.cl_diverged)),
            ]
        )
    return Table(
        [
            "inputs",
            "n",
            "val acc (%)",
            "agreement (%)",
            "match (%)",
            "gap mean (%)",
            "gap max (%)",
            "|e| mean (%)",
            "diverged",
        ],
        rows,
        ["l"] + ["r"] * 8,
        "Feature ablation: behaviour cloning on the same base data, same hidden size and epochs, "
        "closed loop on the same validation episodes as the DAgger table.",
    )


# ---------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------
def rounds_figure(r: pd.DataFrame, dpi: int) -> bytes:
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    keys = [
        ("mpc_agreement", "agreement with the expert (%)", 100.0),
        ("cl_match_share", "segments within 0.5 % (of the expert's) (%)", 100.0),
        ("cl_ss_gap_mean_pct", "mean |e_net − e_expert| (% of Vref)", 1.0),
    ]
    with rc_context(RC):
        fig = Figure(figsize=(11.5, 3.3))
        axs = fig.subplots(1, 3)
        for ax, (k, lab, sc) in zip(axs, keys):
            for m, col in (("dagger", "tab:blue"), ("bc", "tab:orange")):
                d = r[r["method"] == m]
                if not len(d):
                    continue
                mean = d.groupby("round")[k].mean() * sc
                ax.plot(mean.index, mean.values, "-o", color=col, label=m, lw=1.6, ms=4)
                ax.scatter(d["round"] + (0.06 if m == "bc" else -0.06), d[k] * sc, s=10, color=col, alpha=0.4)
            ax.set_xlabel("round")
            ax.set_ylabel(lab)
            ax.set_xticks(sorted(r["round"].unique()))
        axs[0].legend()
        fig.tight_layout()
        return png(fig, dpi)


def traces_figure(tr: pd.DataFrame, scenario: str, controllers: list[str], dpi: int) -> bytes:
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    styles = {
        "mpc": ("black", "-", 2.2),
        "dagger": ("tab:blue", "--", 1.5),
        "bc": ("tab:orange", ":", 1.6),
        "train_br": ("tab:green", "-.", 1.3),
        "ann_95v": ("tab:red", "-", 1.1),
        "mpc_95v": ("0.5", "-", 1.0),
    }
    d = tr[tr["scenario"] == scenario]
    with rc_context(RC):
        fig = Figure(figsize=(11.5, 5.2))
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        for c in controllers:
            x = d[d["controller"] == c]
            if not len(x):
                continue
            col, ls, lw = styles.get(c, ("C7", "-", 1.0))
            ax1.plot(x["t_s"], x["vc_v"], color=col, ls=ls, lw=lw, label=c)
            ax2.plot(x["t_s"], x["il_a"], color=col, ls=ls, lw=lw * 0.7, label=c)
        ref = d[d["controller"] == d["controller"].iloc[0]]
        ax1.plot(ref["t_s"], ref["vref_v"], color="0.3", lw=0.8, ls=(0, (2, 2)), label="Vref")
        vmax = float(np.nanmax(ref["vref_v"])) * 1.15
        ax1.set_ylim(float(np.nanmin(ref["vref_v"])) * 0.6, vmax)
        ax1.set_ylabel("v_C (V)")
        ax2.set_ylabel("i_L (A)")
        ax2.set_xlabel("t (s)")
        ax1.legend(ncol=4, loc="lower right")
        fig.tight_layout()
        return png(fig, dpi)


# ---------------------------------------------------------------------------------------------
# the section
# ---------------------------------------------------------------------------------------------
def dagger_helped(r: pd.DataFrame, passes: dict | None = None, n_heldout: int = 0) -> tuple[str, dict]:
    """Plain-language verdict from the final round, DAgger vs BC, on the validation episodes.

    A difference counts only when it exceeds the larger of the two methods' standard deviations over
    replicates (with one replicate every difference counts). ``passes`` (from :func:`replicate_passes`)
    adds the held-out scenarios each replicate's final network passes.
    """
    last = int(r["round"].max())
    if last == 0 or not {"dagger", "bc"} <= set(r["method"]):
        return "No DAgger rounds were run.", {}
    f = r[r["round"] == last]
    keys = {"mpc_agreement": +1, "cl_match_share": +1, "cl_ss_gap_mean_pct": -1}  # +1: higher is better
    mean = f.groupby("method")[list(keys)].mean()
    n_rep = int(f["replicate"].nunique()) if "replicate" in f else 1
    sd = f.groupby("method")[list(keys)].std(ddof=1) if n_rep > 1 else None
    better, worse = [], []
    for k, sign in keys.items():
        diff = sign * (mean.loc["dagger", k] - mean.loc["bc", k])
        tol = float(sd[k].max()) if sd is not None and np.isfinite(sd[k]).all() else 0.0
        if diff > tol:
            better.append(k)
        elif diff < -tol:
            worse.append(k)
    if better and not worse:
        verdict = "**DAgger helped**"
    elif worse and not better:
        verdict = "**DAgger made it worse**"
    elif not better and not worse:
        verdict = "**DAgger did not measurably help**"
    else:
        verdict = "**Mixed: DAgger helped on some measures and hurt on others**"
    d, b = mean.loc["dagger"], mean.loc["bc"]
    spread = (
        (
            f" (differences are compared with the spread over {n_rep} replicates: a difference smaller than "
            "the larger standard deviation does not count)"
        )
        if n_rep > 1
        else " (one replicate: no spread)"
    )
    held = ""
    if passes and passes.get("dagger") and passes.get("bc"):
        pd_, pb = passes["dagger"], passes["bc"]
        held = (
            f" Held-out scenarios passed (both criteria) by each replicate's final network: DAgger "
            f"{', '.join(map(str, pd_))}, BC {', '.join(map(str, pb))} of {n_heldout} "
            f"(total {sum(pd_)} vs {sum(pb)})."
        )
    text = (
        f"{verdict} on the validation episodes{spread}: after {plural(last, 'round')} with equal label counts, "
        f"agreement with the expert {num(100 * d['mpc_agreement'], 1)} % (DAgger) vs "
        f"{num(100 * b['mpc_agreement'], 1)} % (BC); segments within 0.5 % where the expert is "
        f"{num(100 * d['cl_match_share'], 1)} % vs {num(100 * b['cl_match_share'], 1)} %; mean steady-state gap "
        f"to the expert {num(d['cl_ss_gap_mean_pct'], 3)} % vs {num(b['cl_ss_gap_mean_pct'], 3)} % of Vref."
        + held
    )
    return text, {"dagger": dict(d), "bc": dict(b), "better": better, "worse": worse}


def general_blocks(art, opts: dict) -> list:
    """The section's blocks ([] when the dagger stage has not run); figures as ``Fig`` blocks."""
    g = load_general(getattr(art, "data_dir", None), getattr(art, "inputs", None))
    if g is None:
        return []
    dpi = int(opts.get("dpi", 100))
    B = [Heading(2, "Generalisation across references, loads and parameters (DAgger)", "general")]
    src = deployed_source(g["meta"])
    B.append(
        Para(
            "The paper trained and tested at one reference (95 V). Here the expert is sampled on many randomised "
            "episodes (below), a network is trained on them, refined by DAgger (roll the network out, label the "
            "states it visits with the MPC, aggregate, retrain) and compared with behaviour cloning (BC) that gets "
            "the same number of labels from more expert roll-outs. The closed loop's `ann_br` in this report is "
            f"the **{'DAgger network (dagger/dagger/)' if src == 'dagger' else 'train stage network (train/br/)'}** "
            "(`general.controller_source`)."
        )
    )
    B.append(Tab(dataset_table(g)))
    if g["heldout"] is not None and len(g["heldout"]):
        B.append(Heading(3, "Held-out scenarios", "general-heldout"))
        tables, verdicts = heldout_tables(g)
        deployed = "dagger" if src == "dagger" else "train_br"
        mine = [v for v in verdicts if v["controller"] == deployed]
        if mine:
            ok = [v["scenario"] for v in mine if v["ss_ok"] and v["settle_ok"]]
            bad = [v for v in mine if not (v["ss_ok"] and v["settle_ok"])]
            line = (
                f"The deployed network (`{deployed}`) meets both criteria on {len(ok)} of {len(mine)} held-out "
                f"scenarios (worst steady-state error {num(max(v['max_ss_err_pct'] for v in mine), 3)} % of Vref)."
            )
            items = [
                f"{md_code(v['scenario'])}: "
                + (
                    "steady state off in segments " + str(v["ss_fail_segments"]) + "; "
                    if not v["ss_ok"]
                    else ""
                )
                + ("settling off in segments " + str(v["settle_fail_segments"]) if not v["settle_ok"] else "")
                for v in bad
            ]
            B.append(Para(line))
            if items:
                B.append(Bullets(items))
        reps = replicate_passes(verdicts)
        n_sc = len({v["scenario"] for v in verdicts})
        if len(reps.get("dagger", [])) > 1:
            B.append(
                Para(
                    "Held-out scenarios passed by the final network of each replicate (seed): "
                    + "; ".join(
                        f"{m}: {', '.join(str(k) for k in reps[m])} of {n_sc}"
                        for m in ("dagger", "bc")
                        if reps.get(m)
                    )
                    + "."
                )
            )
        b95 = [v for v in verdicts if v["controller"] == "ann_95v"]
        if b95:
            B.append(
                Para(
                    f"The 95 V-only network ({md_code((g['meta'].get('baseline') or {}).get('path', '?'))}) meets them on "
                    f"{sum(v['ss_ok'] and v['settle_ok'] for v in b95)} of {len(b95)} (worst steady-state error "
                    f"{num(max(v['max_ss_err_pct'] for v in b95), 1)} %): that is what generalisation buys."
                )
            )
        B.append(
            Bullets(
                [
                    f"`{c}`: {controller_names(g['meta'])[c]}"
                    for c in _controllers(list(dict.fromkeys(g["heldout"]["controller"])))
                    if c in NAMES
                ]
            )
        )
        for t in tables:
            B.append(Tab(t))
        if g["traces"] is not None and len(g["traces"]):
            scn = (
                "heldout_vref_steps"
                if (g["traces"]["scenario"] == "heldout_vref_steps").any()
                else g["traces"]["scenario"].iloc[0]
            )
            ctls = [c for c in ("mpc", "dagger", "bc", "ann_95v") if (g["traces"]["controller"] == c).any()]
            B.append(
                Fig(
                    f"general_traces_{scn}.png",
                    traces_figure(g["traces"], scn, ctls, dpi),
                    f"{md_text(scn)}: output voltage and inductor current (every 10th sample) of the MPC, the DAgger and "
                    "BC networks and the 95 V-only network.",
                )
            )
    B.append(Heading(3, "DAgger against behaviour cloning", "general-dagger"))
    passes, n_held = {}, 0
    if g["heldout"] is not None and len(g["heldout"]):
        from ..learning.dagger import heldout_verdicts

        vs = heldout_verdicts(g["heldout"], "mpc", TOL_PCT, SETTLE_REL)
        passes, n_held = replicate_passes(vs), len({v["scenario"] for v in vs})
    text, _ = dagger_helped(g["rounds"], passes, n_held)
    B.append(Para(text))
    B.append(Tab(rounds_table(g)))
    B.append(
        Fig(
            "general_rounds.png",
            rounds_figure(g["rounds"], dpi),
            "Per round: agreement with the expert, share of segments within 0.5 % (of those the expert "
            "manages) and mean steady-state gap to the expert; lines are means, dots single replicates.",
        )
    )
    if g["ablation"] is not None and len(g["ablation"]):
        B.append(Heading(3, "Which inputs the network needs", "general-ablation"))
        B.append(Tab(ablation_table(g)))
    skipped = g["meta"].get("ablation_skipped") or {}
    if skipped:
        B.append(
            Para(
                "Feature sets not run: "
                + "; ".join(f"{md_code(k)} ({md_text(v)})" for k, v in skipped.items())
                + "."
            )
        )
    return B


__all__ = ["dagger_helped", "general_blocks", "heldout_tables", "load_general", "rounds_table"]
