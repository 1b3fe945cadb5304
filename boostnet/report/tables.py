"""Report tables as plain data (header + rows of strings); render.py turns them into Markdown/HTML."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from boostnet.text import plural

from .claims import PAPER, Claim, episode_count
from .render import Table, md_text  # Table lives with the renderers; imported from here too
from .view import PAPER_FIGURE, EvalView, fmt_ohm, label


def num(x, nd=2, scale=1.0) -> str:
    """A table cell: NaN -> '–', inf -> '∞'."""
    if x is None:
        return "–"
    try:
        x = float(x) * scale
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{nd}f}"


def pm(mean, sd, nd=2, scale=1.0) -> str:
    if not np.isfinite(mean):
        return "–"
    return f"{num(mean, nd, scale)} ± {num(sd, nd, scale)}" if np.isfinite(sd) else num(mean, nd, scale)


# ---------------------------------------------------------------------------------------------
# data set
# ---------------------------------------------------------------------------------------------
def dataset_table(art) -> Table:
    m = art.simulate_meta
    s = art.samples
    rows, rpc = int(m["rows"]), m["rows_per_class"]
    n0, n1 = int(rpc.get("0", 0)), int(rpc.get("1", 0))
    sc = m.get("scenario") or {}
    k = episode_count(m)
    # Spacing of the logged samples (the switching period, or a multiple of it with dataset.stride).
    T = float(np.median(np.diff(s["t_s"].to_numpy()))) if len(s) > 1 else float("nan")
    out = [
        ["samples", f"{rows}"],
        ["switch ON (class 1)", f"{n1} ({num(100 * n1 / max(rows, 1), 1)} %)"],
        ["switch OFF (class 0)", f"{n0} ({num(100 * n0 / max(rows, 1), 1)} %)"],
        [
            "episode" if k == 1 else "episodes",
            f"{'' if k == 1 else f'{k} draws of '}{md_text(sc.get('name', '?'))}, {num(sc.get('duration_s'), 3)} s"
            f"{'' if k == 1 else ' each'}, a sample every {num(1e6 * T, 1)} µs",
        ],
        ["Vref (V)", ", ".join(f"{v:g}" for v in sorted(s["vref_v"].unique()))],
        ["Vc range (V)", f"{num(s['vc_v'].min())} … {num(s['vc_v'].max())}"],
        ["iL range (A)", f"{num(s['il_a'].min())} … {num(s['il_a'].max())}"],
        ["seed", md_text(m.get("seed", "?"))],
    ]
    for k, d in art.splits.items():
        share = 100 * float(d["s_opt"].mean()) if len(d) else float("nan")
        out.append(
            [
                f"split: {k}",
                f"{len(d)} rows ({num(100 * len(d) / max(rows, 1), 1)} %), switch ON {num(share, 1)} %",
            ]
        )
    return Table(["quantity", "value"], out, ["l", "l"], "The MPC's logged decisions (simulate, split).")


def load_schedule_table(art) -> Table:
    sc = art.simulate_meta.get("scenario") or {}
    loads = sc.get("load_ohm") or []
    s = art.samples
    dur = float(sc.get("duration_s", s["t_s"].iloc[-1]))
    vref = float(np.median(s["vref_v"]))
    rows = []
    for j, (t, r) in enumerate(loads):
        r = math.inf if r is None else float(r)
        t1 = float(loads[j + 1][0]) if j + 1 < len(loads) else dur
        seg = s[(s["t_s"] >= t - 1e-12) & (s["t_s"] < t1 - 1e-12)]
        on = 100 * float(seg["s_opt"].mean()) if len(seg) else float("nan")
        p = 0.0 if math.isinf(r) else vref**2 / r
        rows.append([f"{t:g} – {t1:g}", fmt_ohm(r), num(p, 0), str(len(seg)), num(on, 1)])
    return Table(
        ["time (s)", "load", "P at Vref (W)", "samples", "switch ON (%)"],
        rows,
        caption="Load levels of the training episode.",
    )


# ---------------------------------------------------------------------------------------------
# grid search and models
# ---------------------------------------------------------------------------------------------
def search_summary(res: pd.DataFrame) -> pd.DataFrame:
    cols = {"val_accuracy": ["mean", "std", "count"], "train_accuracy": ["mean"], "fit_time_s": ["mean"]}
    if "gamma" in res:
        cols["gamma"] = ["mean"]
    if "n_params" in res:
        cols["n_params"] = ["max"]
    g = res.groupby(["model", "hidden"]).agg(cols)
    g.columns = ["_".join(c) for c in g.columns]
    return g.reset_index()


def search_table(art) -> Table:
    res, sel = art.search, art.selected
    summ = search_summary(res)
    models = [m for m in ("br", "mlp") if m in set(summ["model"])] + sorted(
        set(summ["model"]) - {"br", "mlp"}
    )
    hs = sorted(summ["hidden"].unique())
    cols = ["hidden"]
    for m in models:
        t = md_text(m)
        cols += [f"{t} val acc (%)", f"{t} train acc (%)"]
        if m == "br" and "gamma_mean" in summ:
            cols += ["br γ / params"]
        cols += [f"{t} fit (s)"]
    rows, marks = [], []
    idx = summ.set_index(["model", "hidden"])
    for h in hs:
        tag = []
        if h == int(sel["hidden"]):
            tag.append("selected")
        if h == sel.get("best_hidden") and h != int(sel["hidden"]):
            tag.append("best")
        if h == PAPER["hidden"]:
            tag.append("paper")
        row = [f"{h}" + (f" ({', '.join(tag)})" if tag else "")]
        for m in models:
            if (m, h) not in idx.index:
                row += ["–", "–"] + (["–"] if m == "br" and "gamma_mean" in summ else []) + ["–"]
                continue
            r = idx.loc[(m, h)]
            row += [
                pm(r["val_accuracy_mean"], r["val_accuracy_std"], 2, 100),
                num(r["train_accuracy_mean"], 2, 100),
            ]
            if m == "br" and "gamma_mean" in summ:
                npar = r.get("n_params_max", float("nan"))
                row += [f"{num(r['gamma_mean'], 1)} / {num(npar, 0)}"]
            row += [num(r["fit_time_s_mean"], 2)]
        rows.append(row)
        marks.append("hl" if "selected" in tag else "")
    n_seeds = int(summ["val_accuracy_count"].max()) if len(summ) else 0
    budget = sel.get("budget") if isinstance(sel.get("budget"), dict) else {}
    bud = (
        (
            "; iteration budget per fit: "
            + ", ".join(f"{md_text(k)} {md_text(v)}" for k, v in sorted(budget.items(), key=str))
        )
        if budget
        else ""
    )
    cap = (
        f"Validation accuracy per hidden size, mean ± sd over {plural(n_seeds, 'seed')}; selection rule "
        f"'{md_text(sel.get('rule', '?'))}' on the {md_text(sel.get('select_by', '?'))} curve picked "
        f"{md_text(sel['hidden'])}{bud}."
    )
    return Table(cols, rows, caption=cap, marks=marks)


def n_params_of(art, model: str) -> float:
    t = art.train.get(model, {})
    if "n_params" in t:
        return float(t["n_params"])
    net = art.networks.get(model)
    if net is not None:
        return float(sum(np.asarray(net.arrays[k]).size for k in ("W1", "b1", "W2", "b2")))
    return float("nan")


def models_table(art) -> Table:
    rows = []
    for m, t in art.train.items():
        cm = np.asarray(t["confusion_matrix"], dtype=float)
        acc_cm = float(np.trace(cm) / cm.sum()) if cm.sum() else float("nan")
        rows.append(
            [
                md_text(m),
                md_text(t.get("hidden", "–")),
                num(n_params_of(art, m), 0),
                num(t.get("gamma"), 1) if "gamma" in t else "–",
                md_text(t.get("epochs", "–")),
                md_text(t.get("stop_reason", "–")),
                num(t.get("train_accuracy"), 2, 100),
                num(t.get("val_accuracy"), 2, 100),
                num(t.get("test_accuracy"), 2, 100),
                num(acc_cm, 2, 100),
                num(t.get("fit_time_s"), 2),
            ]
        )
    return Table(
        [
            "model",
            "hidden",
            "params",
            "γ (eff. params)",
            "epochs",
            "stop",
            "train acc (%)",
            "val acc (%)",
            "test acc (%)",
            "acc. of matrix (%)",
            "fit (s)",
        ],
        rows,
        caption="Trained networks (train stage). 'acc. of matrix' is recomputed from the confusion matrix.",
    )


# ---------------------------------------------------------------------------------------------
# closed loop
# ---------------------------------------------------------------------------------------------
KEY_METRICS = [  # (metric, header, scale, digits)
    ("settling_time_s", "settle (ms)", 1e3, 1),
    ("overshoot_pct", "over (%)", 1, 2),
    ("undershoot_pct", "under (%)", 1, 2),
    ("steady_state_error_v", "ss err (V)", 1, 3),
    ("ripple_pp_v", "ripple (V)", 1, 3),
    ("iae_vs", "IAE (V·s)", 1, 3),
    ("peak_il_a", "peak iL (A)", 1, 1),
    ("switching_freq_hz", "f_sw (kHz)", 1e-3, 2),
    ("osc_period_s", "osc (ms)", 1e3, 1),
    ("mpc_agreement", "agree (%)", 100, 1),
]


def segment_verdict(ev: EvalView, c: str, s: str, g: int, band: float) -> str:
    """The per-segment "regulates" cell: yes / no, and why not where the metrics say (a limit cycle)."""
    if ev.segment_regulates(c, s, g, band):
        return "yes"
    return "no (limit cycle)" if ev.get(c, s, g, "limit_cycle") == 1.0 else "no"


def regulation_table(ev: EvalView, band: float) -> Table:
    """Scenario x controller: does it regulate (every segment regulates, no divergence)?
    Cell: ✓/✗ and the worst |steady-state error| over the segments."""
    rows, marks = [], []
    for s in ev.scenarios:
        row = [md_text(s)]
        for c in ev.controllers:
            if not ev.has(c, s):
                row.append("–")
                continue
            ok, worst = ev.regulates(c, s, band)
            tag = "diverged" if ev.diverged(c, s) else f"{num(worst, 2)} V"
            row.append(("✓ " if ok else "✗ ") + tag)
        rows.append(row)
        marks.append("")
    return Table(
        ["scenario"] + [md_text(c) for c in ev.controllers],
        rows,
        ["l"] + ["r"] * len(ev.controllers),
        f"Regulation over all scenarios: ✓ = every segment regulates (its whole last window "
        f"within ±{100 * band:g} % of Vref, no limit cycle, no divergence); "
        "the value is the worst |steady-state error| over the segments.",
        marks,
    )


#: Stability verdict on DC-microgrid scenarios: a sustained oscillation is a peak-to-peak voltage
#: ripple in the last segment's steady window above this fraction of Vref (regulating runs here
#: measure 0.000-0.01 V, about 1e-4 of Vref; a limit cycle around a CPL swings volts).
STABILITY_RIPPLE = 0.01


def stability(ev: EvalView, c: str, s: str, band: float) -> tuple[str, str]:
    """(verdict, why) of ``c`` on DC-microgrid scenario ``s``, the rules in this order:

    * ``unstable``: it diverged, the load's I/P part cut out (the bus collapsed below
      ``load_cutout_v``), or the last segment's steady window swings more than
      STABILITY_RIPPLE x Vref peak to peak (a sustained oscillation);
    * ``off``: none of that, but the last segment does not end within +-band of its Vref (or has no
      steady state): it does not regulate, and the run does not show an instability;
    * ``stable``: it ends within the band, without oscillation or cut-out. ``why`` then gives the
      lowest voltage after start-up (segments 1..; the only segment when there is one).
    """
    segs = ev.segments(s) or [0]
    last = max(segs)
    vref = abs(ev.vref(s, last))
    err = ev.get(c, s, last, "steady_state_error_v")
    ripple = ev.get(c, s, last, "ripple_pp_v")
    cuts = ev.get(c, s, 0, "load_cuts")
    if ev.diverged(c, s):
        return "unstable", "diverged"
    if cuts > 0:
        return (
            "unstable",
            f"load cut out at {num(1e3 * ev.get(c, s, 0, 'load_cut_at_s'), 1)} ms ({int(cuts)}x)",
        )
    if np.isfinite(ripple) and ripple > STABILITY_RIPPLE * vref:
        return "unstable", f"oscillates ({num(ripple, 2)} V p-p)"
    if not np.isfinite(err):
        return "off", "no steady state"
    if not abs(err) <= band * vref:
        return "off", f"ends {num(err, 2)} V off Vref"
    lows = [ev.get(c, s, g, "v_min_v") for g in (segs[1:] or segs)]
    lows = [v for v in lows if np.isfinite(v)]
    return "stable", f"min {num(min(lows), 1)} V" if lows else "stable"


MARK = {"stable": "✓ stable, ", "off": "○ ", "unstable": "✗ unstable: "}


def stability_table(ev: EvalView, band: float) -> Table | None:
    """DC-microgrid scenario x controller: the stability verdict (:func:`stability`)."""
    scen = [s for s in ev.scenarios if ev.scenario[s].microgrid]
    if not scen:
        return None
    rows, marks = [], []
    for s in scen:
        row = [md_text(s)]
        for c in ev.controllers:
            if not ev.has(c, s):
                row.append("–")
                continue
            verdict, why = stability(ev, c, s, band)
            row.append(MARK[verdict] + why)
        rows.append(row)
        marks.append("")
    return Table(
        ["scenario"] + [md_text(c) for c in ev.controllers],
        rows,
        ["l"] + ["l"] * len(ev.controllers),
        "Stability on the DC-microgrid scenarios. ✗ unstable: diverged, the load's constant-current/power "
        "part cut out (the output fell below its undervoltage cut-out), or the last segment's steady window "
        f"swings more than {100 * STABILITY_RIPPLE:g} % of Vref peak to peak (a sustained oscillation). "
        f"○: none of these, but the run does not end within ±{100 * band:g} % of Vref (it does not "
        'regulate). ✓ stable: it ends inside that band; "min" is the lowest output voltage after '
        "start-up (segments 1, 2, ...).",
        marks,
    )


def scenario_metrics_table(ev: EvalView, scenario: str, paper: bool = True, band: float = 0.02) -> Table:
    """``paper=False``: no "(paper Fig. n)" in the caption (a paper name on other content). The last
    column is the segment's own verdict (:func:`segment_verdict`); the scenario's is apart."""
    sc = ev.scenario[scenario]
    cols = ["controller", "segment"] + [h for _, h, _, _ in KEY_METRICS] + ["regulates"]
    rows, marks = [], []
    for c in ev.controllers:
        if not ev.has(c, scenario):
            continue
        flags = []
        if ev.diverged(c, scenario):
            flags.append("⚠ diverged")
        if ev.failed_to_boost(c, scenario):
            flags.append("⚠ no boost")
        for g in ev.segments(scenario):
            name = md_text(c) + (" " + " ".join(flags) if flags and g == 0 else "")
            rows.append(
                [name, sc.segment_label(g)]
                + [num(ev.get(c, scenario, g, k), d, s) for k, _, s, d in KEY_METRICS]
                + [segment_verdict(ev, c, scenario, g, band)]
            )
            marks.append("bad" if flags else "")
    fig = PAPER_FIGURE.get(scenario) if paper else None
    cap = (
        md_text(scenario)
        + (f" (paper {fig})" if fig else "")
        + ": metrics per segment (boostnet.metrics definitions); 'osc' is the period of a visible "
        "slow oscillation, 'regulates' the segment's own verdict (the whole last window inside the "
        f"±{100 * band:g} % band, no limit cycle, no divergence)."
    )
    return Table(cols, rows, ["l", "l"] + ["r"] * len(KEY_METRICS) + ["l"], cap, marks)


# ---------------------------------------------------------------------------------------------
# claims, environment
# ---------------------------------------------------------------------------------------------
def claims_table(claims: list[Claim]) -> Table:
    rows = [[c.claim, c.source, c.paper, c.measured, c.criterion, c.verdict, c.reason] for c in claims]
    marks = [
        {"reproduced": "ok", "differs": "warn", "not reproduced": "bad"}.get(c.verdict, "") for c in claims
    ]
    return Table(
        ["claim", "where", "paper", "measured", "rule (tolerance)", "verdict", "reason"],
        rows,
        ["l"] * 7,
        "Each claim of the paper beside the measured value; the verdict is computed from the numbers.",
        marks,
    )


def environment_table(env: dict) -> Table:
    return Table(
        ["item", "value"],
        [[md_text(k), md_text(v)] for k, v in env.items()],
        ["l", "l"],
        "Software and run settings.",
    )


def _settings(d: dict) -> str:
    return ", ".join(
        f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
        for k, v in sorted(d.items())
        if k != "name" and not isinstance(v, (dict, list))
    )


def controller_legend_table(ev: EvalView, art=None) -> Table:
    """The controllers with the settings they ran with (from evaluate/meta.json and train/)."""
    conf = ev.meta.get("config") or {}
    ctrl_cfg = conf.get("controllers") or {}
    rows = []
    for c in ev.controllers:
        if c == "mpc":
            st = _settings(conf.get("expert") or {})
        elif c.startswith("ann_") and art is not None and c[4:] in art.train:
            t = art.train[c[4:]]
            st = f"hidden = {t.get('hidden', '?')}, test accuracy = {num(t.get('test_accuracy'), 2, 100)} %"
            mcfg = (conf.get("models") or {}).get(c[4:]) or {}
            extra = {k: mcfg[k] for k in ("solver",) if k in mcfg}
            if "epochs" in t:
                extra["epochs"] = t["epochs"]
            if extra:
                st += ", " + _settings(extra)
        else:
            st = _settings(ctrl_cfg.get(c) or {})
        rows.append([md_text(c), md_text(label(c)), md_text(st or "–")])
    return Table(["controller", "description", "settings"], rows, ["l", "l", "l"])


# ---------------------------------------------------------------------------------------------
# replicates and splits (issue 16)
# ---------------------------------------------------------------------------------------------
def _f(x) -> float:
    """A recorded number, or NaN (JSON null: a model without that figure, e.g. the MLP's gamma)."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def _stats(xs) -> tuple[str, str]:
    a = np.array([x for x in xs if x is not None and np.isfinite(x)], dtype=float)
    if a.size == 0:
        return "–", "–"
    sd = a.std(ddof=1) if a.size > 1 else float("nan")
    return f"{a.mean():.4g} ± {sd:.3g}" if a.size > 1 else f"{a.mean():.4g}", f"{a.min():.4g} – {a.max():.4g}"


def replicates_table(art) -> Table | None:
    """Every restart of the train stage (one initialisation each, seeds seed, seed+1, ...): test
    accuracy, gamma, epochs, stop reason and the closed loop on the first paper scenario; then
    mean ± sd and min–max over the seeds, MATLAB's single initialisation (the first seed) and the
    restart the train stage kept (``train.select``)."""
    rep = getattr(art, "replicates", None)
    rows = []
    for m, t in art.train.items():
        rs = t.get("restarts") or []
        if not rs:
            continue

        def closed(seed, metric, _m=m):
            if rep is None:
                return float("nan")
            sel = rep[(rep.model == _m) & (rep.seed == seed) & (rep.metric == metric) & (rep.segment == 0)]
            return float(sel["value"].iloc[0]) if len(sel) else float("nan")

        per = []
        for r in rs:
            per.append(
                {
                    "seed": r["seed"],
                    "test": 100 * _f(r.get("test_accuracy")),
                    "gamma": _f(r.get("gamma")),
                    "n_params": r.get("n_params"),
                    "epochs": r.get("epochs"),
                    "stop": r.get("stop_reason", "–"),
                    "settle": 1e3 * closed(r["seed"], "settling_time_s"),
                    "agree": 100 * closed(r["seed"], "mpc_agreement"),
                }
            )

        def row(label_, p, _m=m):
            gamma = num(p["gamma"], 1) if np.isfinite(p["gamma"]) else "–"
            return [md_text(_m), md_text(label_), num(p["test"], 2), gamma, md_text(p["epochs"]),
                    md_text(p["stop"]), num(p["settle"], 1), num(p["agree"], 1)]  # fmt: skip

        rows += [row(f"{p['seed']}{' (kept)' if p['seed'] == t.get('seed') else ''}", p) for p in per]
        for label_, pick in (("mean ± sd", 0), ("min – max", 1)):
            rows.append(
                [
                    md_text(m),
                    label_,
                    _stats([p["test"] for p in per])[pick],
                    _stats([p["gamma"] for p in per])[pick],
                    _stats([_f(p["epochs"]) for p in per])[pick],
                    md_text(
                        ", ".join(
                            f"{s} {sum(p['stop'] == s for p in per)}"
                            for s in sorted({p["stop"] for p in per})
                        )
                    ),
                    _stats([p["settle"] for p in per])[pick],
                    _stats([p["agree"] for p in per])[pick],
                ]
            )
        first = per[0]
        kept = next((p for p in per if p["seed"] == t.get("seed")), first)
        rows.append(row(f"MATLAB: one initialisation (seed {first['seed']})", first))
        rows.append(row(f"best of {len(per)} by {t.get('selected_by', 'val_accuracy')}", kept))
    if not rows:
        return None
    return Table(
        ["model", "seed", "test acc (%)", "γ", "epochs", "stop", "settle on paper_normal (ms)", "agree (%)"],
        rows,
        caption="Replicates: each restart of the train stage is one initialisation (its seed); the closed loop is "
        "each restart's network on the first paper scenario evaluated (evaluate/replicates.parquet), segment 0. "
        "The kept one is chosen by train.select; MATLAB trains one initialisation (the first row's seed). "
        "'–' in the settling column: never settles in the band.",
    )


def split_table(art) -> Table | None:
    """The configured split against the other method: test accuracy (one fit each, same seed and
    size) and the share of test samples with a training sample one sample period away."""
    sm = getattr(art, "split_meta", None) or {}
    if "method" not in sm:
        return None
    rows = []
    alt = sm.get("alt") or {}
    for method, meta, key in ((sm["method"], sm, None), (alt.get("method"), alt, "alt_split")):
        if not method:
            continue
        accs = []
        for m, t in art.train.items():
            acc = t.get("test_accuracy") if key is None else (t.get(key) or {}).get("test_accuracy")
            accs.append(f"{md_text(m)} {num(acc, 2, 100)} %" if acc is not None else f"{md_text(m)} –")
        rows.append(
            [
                md_text(method) + (" (used)" if key is None else ""),
                "; ".join(accs),
                num(meta.get("test_with_train_neighbour_share"), 1, 100),
                num(1e6 * float(meta.get("neighbour_within_s", float("nan"))), 0),
            ]
        )
    return Table(
        ["split.method", "test accuracy", "test samples with a training neighbour (%)", "within (µs)"],
        rows,
        caption="Random against blocked split of the same samples. 'random' shuffles a time series: most test samples "
        "then have a training sample one period away, so its test accuracy measures interpolation; 'blocked' tests "
        "on the last stretch of the run (train first, test last). The used split's row is the kept network; the "
        "other is one fit (first seed) on split/alt/.",
    )


RULE_LABELS = {
    "closed_loop": "closed loop (default): smallest size whose best restart meets the margins",
    "one_se": "one-SE rule on the mean validation accuracy",
    "best": "best mean validation accuracy (the paper's criterion)",
}


def selection_table(art) -> Table | None:
    """Which network each selection rule picks, and how it drives the converter on the validation
    scenarios (search/selected.json's ``rules``)."""
    rules = art.selected.get("rules") or {}
    if not rules:
        return None
    rows, marks = [], []
    for key, lab in RULE_LABELS.items():
        r = rules.get(key)
        if not r:
            continue
        tag = " (used)" if key == art.selected.get("rule") else ""
        rows.append(
            [
                md_text(lab) + tag,
                str(r["hidden"]),
                str(r["seed"]),
                num(r["val_accuracy"], 2, 100),
                "yes" if r["passed"] else "no",
                num(r["worst_use"], 2),
                md_text(r.get("failures") or "–"),
            ]
        )
        marks.append("hl" if tag else ("bad" if not r["passed"] else ""))
    sb = rules.get("closed_loop_search_budget") or {}
    cap = (
        "Each rule's network (train.restarts fits at the training budget; the offline rules keep the restart "
        "with the best validation accuracy) in closed loop on the validation scenarios (imitation.scenarios), "
        "beside the expert. Margin use: the worst over every check and segment, ≤ 1 passes."
    )
    if "hidden" in sb:
        cl = rules.get("closed_loop", {}).get("hidden")
        same = "the same size" if sb["hidden"] == cl else f"{sb['hidden']} instead of {cl}"
        cap += (
            f" The closed-loop rule on the grid's own fits (search budget, fewer restarts) picks "
            f"{'no size' if sb['hidden'] is None else same}."
        )
    for m, r in sorted((rules.get("closed_loop_by_model") or {}).items()):
        if m != art.selected.get("select_by"):
            cap += (
                f" The {md_text(m)} baseline's own size, by the same rule on its grid fits (search.per_model): "
                f"{r['hidden']} ({'a restart within' if r['passed'] else 'none within'} the margins)."
            )
    return Table(
        ["rule", "hidden", "seed", "val acc (%)", "meets margins", "margin use", "first failures"],
        rows,
        align=["l", "r", "r", "r", "l", "r", "l"],
        caption=cap,
        marks=marks,
    )


def feature_set_table(art) -> Table | None:
    """Is the expert's decision a function of the network's inputs? search/feature_sets.json."""
    fs = art.feature_sets
    if not fs:
        return None
    used = art.networks["br"].features if "br" in art.networks else []
    rows = [
        [
            md_text(", ".join(r["features"])) + (" (the network's inputs)" if r["features"] == used else ""),
            *(num(r["error"][str(k)], 2, 100) for k in fs["k"]),
        ]
        for r in fs["sets"]
    ]
    return Table(
        ["features", *(f"{k}-NN error (%)" for k in fs["k"])],
        rows,
        caption=(
            f"Leave-one-{md_text(fs['group'])}-out k-nearest-neighbour error of the expert's labels on each feature "
            f"set ({fs['groups']} groups, {fs['rows']} samples, features scaled to unit variance on the training "
            f"folds), beside the base rate (always the majority class): {num(fs['base_rate'], 2, 100)} %. An error "
            "near the base rate means the labels are not a function of those inputs; no network of any size "
            "could learn them from them. A caveat of the method: the distance mixes the state's fine scale "
            "(the steady-state strip is a fraction of a volt wide) with the load's coarse one, so an input "
            "the expert ignores raises the error (neighbours are then chosen by load, not by state)."
        ),
    )
