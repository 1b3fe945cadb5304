"""Assemble the report from loaded artifacts: blocks -> Markdown, HTML, figure PNGs, flat metrics."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields

import numpy as np

from boostnet import imitation

from ..errors import ConfigError
from . import figures, front, provenance, tables
from .claims import ANN, ERRATA, PAPER, TOLERANCES, VERDICTS, Context, evaluate_claims, fmt_num
from .decision import decision_map
from .render import (
    Bullets,
    Fig,
    Heading,
    Lead,
    Para,
    Raw,
    Tab,
    Toc,
    dropped_note,
    local_png,
    md_code,
    md_text,
    raw_images,
    safe_file_name,
    to_html,
    to_markdown,
)
from .view import PAPER_FIGURE, PAPER_SCENARIOS, EvalView

TITLE = "Reproduction report: ANN-based voltage control of a DC/DC boost converter"


def defaults() -> dict:
    """The ``report`` section of conf/config.yaml: the report's options where a caller gives none."""
    import yaml

    from boostnet.pipeline.paths import CONF_DIR

    return yaml.safe_load((CONF_DIR / "config.yaml").read_text())["report"]


#: boostnet.metrics' defaults, used only where evaluate/meta.json does not record the evaluate config
FALLBACK_EVALUATE = {"band": 0.02, "steady_window_s": 0.01, "osc_window_s": 0.2}


@dataclass
class Report:
    markdown: str
    html: str
    figures: dict[str, bytes]
    metrics: dict[str, float]
    claims: list = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)  # one line each, for stderr (write_report)


#: the lowest resolution the size budget may push the figures to
MIN_DPI = 40


POSITIVE = (
    "clip_v_factor",
    "clip_i_factor",
    "zoom_post_s",
    "zoom_clip",
    "dpi",
    "max_html_bytes",
    "decision_load_ohm",
    "decision_grid",
)


def options(user: dict | None) -> dict:
    """:func:`defaults` updated by ``user``; unknown keys and bad values are ConfigErrors (a tolerance
    is checked by its field of boostnet.pipeline.settings.Tolerances, the settings' one rule)."""
    from boostnet.pipeline.settings import Tolerances

    checks = {f.name: f.metadata["check"] for f in fields(Tolerances)}
    opts = defaults()
    user = {k: v for k, v in (user or {}).items() if v is not None}
    for k, v in user.items():
        if k not in opts:
            raise ConfigError(f"report.{k}", v, f"one of the keys {sorted(opts)}")
        if k == "tolerances":
            if not isinstance(v, dict):
                raise ConfigError("report.tolerances", v, f"a mapping with keys from {sorted(checks)}")
            continue
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or (k in POSITIVE and v <= 0) or v < 0:
            raise ConfigError(f"report.{k}", v, "a finite number " + ("> 0" if k in POSITIVE else ">= 0"))
    opts.update(user)
    tol = dict(TOLERANCES)
    for k, v in (opts.get("tolerances") or {}).items():
        if k not in checks:
            raise ConfigError(f"report.tolerances.{k}", v, f"one of {sorted(checks)}")
        checks[k](f"report.tolerances.{k}", v)
        tol[k] = v
    opts["tolerances"] = tol
    return opts


# ---------------------------------------------------------------------------------------------
# flat metrics for DVC
# ---------------------------------------------------------------------------------------------
def _put(out: dict, key: str, v):
    if isinstance(v, bool):
        v = float(v)
    if isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(float(v)):
        out[key] = float(v) if not isinstance(v, (int, np.integer)) else int(v)


#: The closed-loop metrics metrics.json keeps (per controller, paper scenario and segment).
COMPACT_METRICS = ("settling_time_s", "steady_state_error_v", "overshoot_pct", "mpc_agreement", "diverged")


def flat_metrics(art, ev: EvalView, claims) -> dict:
    """reports/metrics.json: flat key -> number, compact enough for `dvc metrics show` (a few
    hundred keys): dataset, search, train, eq. (6) as printed, the claims and their numbers, and
    the paper scenarios' headline metrics."""
    out: dict = {}
    m = art.simulate_meta
    _put(out, "dataset.rows", int(m["rows"]))
    _put(out, "dataset.switch_on_share", int(m["rows_per_class"].get("1", 0)) / max(int(m["rows"]), 1))
    for k, d in art.splits.items():
        _put(out, f"dataset.split.{k}.rows", len(d))
    for k in ("hidden", "best_hidden", "paper_hidden"):
        if k in art.selected:
            _put(out, f"search.{k}", art.selected[k])
    for mname, t in art.train.items():
        for k, v in t.items():
            if k != "confusion_matrix":
                _put(out, f"train.{mname}.{k}", v)
        (tn, fp), (fn, tp) = t["confusion_matrix"]
        for k, v in (("tn", tn), ("fp", fp), ("fn", fn), ("tp", tp)):
            _put(out, f"train.{mname}.confusion.{k}", int(v))
    # Compact (what `dvc metrics show` lists): the paper's scenarios and their headline metrics only;
    # every metric of every scenario stays in evaluate/metrics.parquet, the benchmarks in bench.json.
    df = ev.df[ev.df["scenario"].isin(PAPER_SCENARIOS) & ev.df["metric"].isin(COMPACT_METRICS)]
    for c, s, g, k, v in df[["controller", "scenario", "segment", "metric", "value"]].itertuples(index=False):
        _put(out, f"evaluate.{c}.{s}.{int(g)}.{k}", float(v))
    for k, v in (art.literal or {}).items():
        _put(out, f"paper_literal.{k}", v)
    counts = {v: 0 for v in VERDICTS}
    for c in claims:
        counts[c.verdict] += 1
        _put(out, f"claims.{c.key}.reproduced", c.verdict == "reproduced")
        for k, v in c.numbers.items():
            _put(out, f"claims.{c.key}.{k}", v)
    for v, n in counts.items():
        out[f"claims.count.{v.replace(' ', '_')}"] = n
    return dict(sorted(out.items()))


# ---------------------------------------------------------------------------------------------
# consistency checks of the artifacts themselves
# ---------------------------------------------------------------------------------------------
def artifact_checks(art, ev: EvalView) -> list[str]:
    notes = []
    s = art.samples
    rpc = art.simulate_meta["rows_per_class"]
    if int(art.simulate_meta["rows"]) != len(s):
        notes.append(
            f"simulate/meta.json says {md_text(art.simulate_meta['rows'])} rows, samples.parquet has {len(s)}."
        )
    if int(rpc.get("1", 0)) != int(s["s_opt"].sum()):
        notes.append("simulate/meta.json rows_per_class does not match samples.parquet.")
    n_split = sum(len(d) for d in art.splits.values())
    if n_split != len(s):
        notes.append(f"The splits hold {n_split} rows, the samples {len(s)}.")
    for model, t in art.train.items():
        m = md_text(model)
        cm = np.asarray(t["confusion_matrix"], dtype=float)
        if cm.sum() and abs(np.trace(cm) / cm.sum() - float(t["test_accuracy"])) > 1e-9:
            notes.append(
                f"train/{m}: accuracy of the confusion matrix ({fmt_num(100 * np.trace(cm) / cm.sum(), 3)} %) "
                f"≠ test_accuracy ({fmt_num(100 * float(t['test_accuracy']), 3)} %)."
            )
        if len(art.splits.get("test", [])) and cm.sum() != len(art.splits["test"]):
            notes.append(
                f"train/{m}: confusion matrix counts {int(cm.sum())} samples, the test split has "
                f"{len(art.splits['test'])}."
            )
        if "hidden" in t and int(t["hidden"]) != int(art.selected["hidden"]):
            src = f" (source: {md_text(t['hidden_source'])})" if "hidden_source" in t else ""
            notes.append(
                f"train/{m} has {md_text(t['hidden'])} hidden neurons{src}, search selected "
                f"{md_text(art.selected['hidden'])}."
            )
    if int(art.selected["hidden"]) not in set(art.search["hidden"]):
        notes.append(
            f"search/selected.json picks {md_text(art.selected['hidden'])}, which is not in results.parquet."
        )
    for c in ev.controllers:
        if c.startswith("ann") and not np.isfinite(ev.get(c, ev.scenarios[0], 0, "mpc_agreement")):
            notes.append(f"evaluate: no mpc_agreement recorded for {md_code(c)}.")
        for sname in ev.scenarios:
            meta_div = ((ev.meta.get("diverged") or {}).get(c) or {}).get(sname)
            met_div = any(v == 1.0 for v in ev.seg_values(c, sname, "diverged"))
            if meta_div is not None and bool(meta_div) != met_div:
                notes.append(
                    f"evaluate: diverged flag of {md_text(c)}/{md_text(sname)} differs between meta.json and "
                    "metrics.parquet."
                )
    missing_meta = [sname for sname in ev.scenarios if not ev.scenario[sname].d]
    if missing_meta:
        notes.append("evaluate/meta.json lacks the scenarios " + ", ".join(map(md_text, missing_meta)) + ".")
    return notes


# ---------------------------------------------------------------------------------------------
# the document
# ---------------------------------------------------------------------------------------------
def decision_maps(art, opts, expert_cfg, plant, band) -> list:
    """[(label, DecisionMap)]: the whole range of the training samples, and a zoom on the samples
    inside the settling band (the operating region), both at the most common Vref of the data."""
    s = art.samples
    vref = float(s["vref_v"].mode().iloc[0])
    vin = float(np.median(s["vin_v"])) if "vin_v" in s else float(plant["vin_v"])
    v_lo, v_hi = float(s["vc_v"].min()), max(float(s["vc_v"].max()), vref)
    span = v_hi - v_lo
    ranges = [
        (
            "full range",
            (v_lo - 0.03 * span, v_hi + 0.03 * span),
            (min(0.0, float(s["il_a"].min())), 1.05 * float(s["il_a"].max())),
        )
    ]
    near = s[np.isclose(s["vref_v"], vref) & (np.abs(s["vc_v"] - vref) <= band * abs(vref))]
    if len(near) > 1:
        vmin, vmax = float(near["vc_v"].min()), float(near["vc_v"].max())
        imin, imax = float(near["il_a"].min()), float(near["il_a"].max())
        dv, di = max(vmax - vmin, 0.01 * band * vref), max(imax - imin, 1.0)
        ranges.append(
            (
                "operating region",
                (vmin - 0.15 * dv, vmax + 0.15 * dv),
                (max(min(0.0, imin), imin - 0.15 * di), imax + 0.15 * di),
            )
        )
    load, n = float(opts["decision_load_ohm"]), int(opts["decision_grid"])
    return [
        (lab, decision_map(expert_cfg, plant, art.networks, vref, load, vin, vr, ir, n))
        for lab, vr, ir in ranges
    ]


def build_report(art, user_opts: dict | None, env: dict, expert_cfg: dict, plant: dict) -> Report:
    opts = options(user_opts)
    ev = EvalView(art.metrics, art.evaluate_meta)
    ecfg = (art.evaluate_meta.get("config") or {}).get("evaluate") or {}
    band = float(ecfg.get("band", FALLBACK_EVALUATE["band"]))
    window = float(ecfg.get("steady_window_s", FALLBACK_EVALUATE["steady_window_s"]))
    opts["steady_window_s"] = window
    osc = float(ecfg.get("osc_window_s", FALLBACK_EVALUATE["osc_window_s"]))
    cx = Context(
        art=art,
        ev=ev,
        expert=expert_cfg,
        plant=plant,
        tol=opts["tolerances"],
        band=band,
        steady_window_s=window,
        osc_window_s=osc,
        margins=((art.selected.get("config") or {}).get("imitation") or {}).get("margins"),
    )
    claims = evaluate_claims(cx)
    prov = provenance.apply(
        claims, art, int(expert_cfg.get("horizon", 1) or 1)
    )  # imports marked, cross-checks

    # decision map: computed once, drawn at whatever dpi the size budget allows
    dms = decision_maps(art, opts, expert_cfg, plant, band)
    traj = None
    mp = art.traces[(art.traces["controller"] == "mpc") & (art.traces["scenario"] == "paper_normal")]
    if len(mp) and ev.shipped("paper_normal"):  # the caption calls it the paper's start-up
        traj = (mp["vc_v"].to_numpy(), mp["il_a"].to_numpy())

    dpi, limit = int(opts["dpi"]), int(opts["max_html_bytes"])
    for attempt in range(5):
        blocks = _blocks(art, ev, claims, cx, dict(opts, dpi=dpi), dms, traj, env, prov)
        html = to_html(blocks, TITLE)
        lower = max(min(dpi, MIN_DPI), int(dpi * 0.8))
        if len(html.encode()) <= limit or lower == dpi or attempt == 4:
            break
        dpi = lower
    warnings = [f"warning: {w}" for w in _extra_figures(art)[1] + _dropped_images(blocks)]
    size = len(html.encode())
    if size > limit:
        # Written anyway (the HTML embeds every figure, there is nothing left to drop), but said twice:
        # a line on stderr and a note at the top. The note's own bytes count, so the size is measured
        # again until the stated number is the file's.
        for _ in range(4):
            note = (
                f"⚠ report.html is {size} bytes, over `report.max_html_bytes` = {limit}, with the figures "
                f"at {dpi} dpi (the lowest this report goes to from `report.dpi` = {int(opts['dpi'])})."
            )
            html = to_html([Para(note)] + blocks, TITLE)
            if len(html.encode()) == size:
                break
            size = len(html.encode())
        blocks = [Para(note)] + blocks
        warnings.append(
            f"warning: report.max_html_bytes={limit} exceeded: report.html is {size} bytes with the figures "
            f"at {dpi} dpi; written anyway"
        )
    md = to_markdown(blocks, TITLE)
    figs = {b.name: b.png for b in blocks if isinstance(b, Fig) and not b.external}
    return Report(md, html, figs, flat_metrics(art, ev, claims), claims, warnings)


MICROGRID_TEXT = (
    "Scenarios with a constant-current or constant-power load (CPL) part, or a modelled source "
    "(series resistance, PV I-V curve, ramp): the load draws v/R + I + P/v, linearised per switching "
    "period at the period's starting voltage and integrated exactly (`boostnet.plant.zip_tangent`; "
    "tested against `solve_ivp`). Below `load_cutout_v` the I and P parts switch off, as a downstream "
    "converter's undervoltage lockout does, and the run records it. The controllers see the load as "
    "the conductance of the current they measure, and the input voltage at the source's terminals. "
    "A CPL's incremental conductance is negative, −P/V²: alone on C = {c_mf} it makes the output grow "
    "away from equilibrium at P/(C V²) = {rate} at 1 kW and 95 V (time constant {tau}). The "
    "inductor's series resistance damps at rL/L = {damp}. The averaged model at a fixed duty D with "
    "a CPL alone is stable while its Jacobian's trace −rL/L + P/(C V²) is negative, up to "
    "P = rL C V²/L = {p_max} at 95 V (its determinant, ((1−D)² − rL P/V²)/(LC), stays positive at "
    "1 kW for any duty below {d_max}), so on this plant the shipped CPLs (at most 1 kW) cannot destabilise even "
    "the open loop (`fixed_duty`); at C = 100 µF that limit is {p_small}."
)


def _cpl_pole(plant: dict) -> dict:
    """The numbers of MICROGRID_TEXT, from the plant (CPL 1 kW at 95 V)."""
    c, l_h, rl = float(plant["c_f"]), float(plant["l_h"]), float(plant["rl_ohm"])
    rate = 1000.0 / (c * 95.0**2)
    return {
        "rate": f"{rate:.3g} 1/s",
        "tau": f"{1e3 / rate:.3g} ms",
        "damp": f"{rl / l_h:.3g} 1/s",
        "p_max": f"{rl * c * 95.0**2 / l_h / 1e3:.3g} kW",
        "p_small": f"{rl * 100e-6 * 95.0**2 / l_h:.3g} W",
        "d_max": f"{1.0 - (rl * 1000.0 / 95.0**2) ** 0.5:.3g}",
    }


def _extra_figures(art) -> tuple[list, list[str]]:
    """([(path, relative path, PNG bytes)] of the benchmarks' decision-cost figures that bench.md does
    not embed itself, [why each other one is left out]): only regular PNG files inside reports_dir."""
    keep, dropped = [], []
    for p in art.extra_figures:
        rel = p.relative_to(art.reports_dir).as_posix()
        if rel in (art.bench_md or ""):
            continue
        real, why = local_png(art.reports_dir, rel)  # e.g. a symlink out of reports_dir
        if real is None:
            dropped.append(f"{rel} left out of the benchmarks section: {why}.")
        else:
            keep.append((p, rel, real.read_bytes()))
    return keep, dropped


def _dropped_images(blocks) -> list[str]:
    """The images of Raw blocks (bench.md) left out, one line each (they are noted in place too)."""
    names = {b.href("figures") for b in blocks if isinstance(b, Fig)}
    return [
        "bench.md: " + dropped_note(alt, ref, why)
        for b in blocks
        if isinstance(b, Raw)
        for alt, ref, _, why in raw_images(b, names)
        if why
    ]


class _Doc:
    """The report's blocks as the sections add them, with the running figure number."""

    def __init__(self):
        self.blocks: list = []
        self.n_figures = 0

    def add(self, block) -> None:
        self.blocks.append(block)

    def fig(self, name, png, caption, **kw) -> None:
        self.n_figures += 1
        self.blocks.append(Fig(name, png, caption, self.n_figures, **kw))


@dataclass(frozen=True)
class _Inputs:
    """What the sections read: the artifacts, the evaluate view, the claims, the context, the options."""

    art: object
    ev: object
    claims: object
    cx: object
    opts: object
    dms: object
    traj: object
    env: object
    prov: object


def _front_section(d: _Doc, i: _Inputs) -> None:
    art, ev, claims, cx, env, prov = i.art, i.ev, i.claims, i.cx, i.env, i.prov
    counts = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    sim_cfg = art.simulate_meta.get("config") or {}
    scale = env.get("scale")
    # The first screen: the conclusion (from the verdicts), the scale, what each verdict word means.
    at = f" (scale {md_code(scale)})" if scale else ""
    d.add(Lead(f"**Conclusion{at}.** " + " ".join(front.conclusion(claims, scale))))
    d.add(Para(front.scale_line(scale, art, ev)))
    d.add(
        Para(
            "**Verdicts:** "
            + ", ".join(f"{n} {v}" for v, n in counts.items() if n)
            + " (the section *The paper's claims* gives each claim's rule and tolerance); each verdict word's rule:"
        )
    )
    d.add(Bullets(front.verdict_lines(claims), css="verdicts"))
    d.add(Toc())
    d.add(
        Para(
            "Every number below is read from the pipeline's artifacts (simulate → split → search → train → evaluate"
            + (", cost" if getattr(art, "cost", None) is not None else "")
            + (", bench" if art.bench is not None else "")
            + (", decision_cost.json" if art.decision_cost is not None else "")
            + "); the only typed-in numbers are the paper's own values "
            "(column *paper*, constant `boostnet.report.claims.PAPER`) and the stated tolerances "
            "(conf/config.yaml's `report.tolerances`, each overridable). "
            f"Plant preset {md_code((sim_cfg.get('plant') or {}).get('name', '?'))}, "
            f"expert {md_code(cx.expert.get('name', '?'))} "
            f"(cost {md_code(cx.expert.get('cost', '?'))}, N = {md_text(cx.expert.get('horizon', '?'))}"
            + (
                f", move blocking {md_code(cx.expert.get('blocking'))} periods"
                f"{', stage costs weighted by block length' if cx.expert.get('weight_by_length') else ''}, "
                f"current limit {md_text(cx.expert.get('i_limit_a'))} A"
                if cx.expert.get("cost") == "voltage"
                else ""
            )
            + ")."
        )
    )
    imported = [md_text(x) for x in prov if " is imported " in x]
    if imported:
        d.add(Para("**Imported** (not made by this pipeline; the claims resting on them are marked ⚠):"))
        d.add(Bullets(imported))
    findings = []
    for c in ev.controllers:
        scs = [s for s in ev.scenarios if ev.has(c, s)]
        bad = [s for s in scs if not ev.regulates(c, s, cx.band)[0]]
        good = len(scs) - len(bad)
        tail = "" if not bad or not good else f" (not in {', '.join(map(md_text, bad))})"
        findings.append(f"{md_code(c)}: {good if good else 'none'} of {len(scs)}{tail}")
    if findings:
        d.add(
            Para(
                f"**Regulation** (every segment ends within ±{fmt_num(100 * cx.band, 0)} % of Vref; the section *Closed loop*), "
                "scenarios per controller:"
            )
        )
        d.add(Bullets(findings))


def _claims_section(d: _Doc, i: _Inputs) -> None:
    claims = i.claims
    d.add(Heading(2, "1. The paper's claims, reproduced or not", "claims"))
    d.add(Tab(tables.claims_table(claims)))


def _errata_section(d: _Doc, i: _Inputs) -> None:
    art = i.art
    d.add(Heading(2, "2. Errata: what cannot be implemented as printed", "errata"))
    d.add(Bullets(list(ERRATA)))
    lit = art.literal
    if lit:
        verdict = "boosts" if lit.get("boosted") else "**never boosts**"
        d.add(
            Para(
                f"Measured with eq. (6) read as printed (voltage-only cost, N = {lit.get('horizon', 1)}) on "
                f"{md_code(lit.get('scenario', 'paper_normal'))}: the switch is ON in {fmt_num(100 * float(lit['switch_on_share']), 1)} % "
                f"of the periods, the output peaks at {fmt_num(float(lit['vc_max_v']), 2, 'V')} and ends at "
                f"{fmt_num(float(lit['vc_final_v']), 2, 'V')} with Vin = {fmt_num(float(lit['vin_v']), 0, 'V')} and Vref = "
                f"{fmt_num(float(lit['vref_v']), 0, 'V')}: the formulation {verdict}. Turning the switch on first lowers "
                "v(k+1) (the boost converter is non-minimum phase), so a one-step voltage cost always prefers OFF. "
                "The expert used for the data therefore tracks a current reference i_ref = clip(K (Vref - v) + b, 0, "
                "I_max) with a cost on the predicted current, which a one-step horizon can follow (the derivation "
                "and the measurements: docs/paper-notes.md, sections 2-3, in the repository)."
            )
        )
    else:
        d.add(Para("The paper-literal check was not run (`evaluate.literal_check=false`): no measurement."))


def _dataset_section(d: _Doc, i: _Inputs) -> None:
    art = i.art
    d.add(Heading(2, "3. Data set", "dataset"))
    d.add(Tab(tables.dataset_table(art)))
    if (art.simulate_meta.get("scenario") or {}).get("load_ohm"):
        d.add(Tab(tables.load_schedule_table(art)))


def _search_section(d: _Doc, i: _Inputs) -> None:
    art, cx, opts = i.art, i.cx, i.opts
    d.add(Heading(2, "4. Network size: grid search", "search"))
    d.add(Tab(tables.search_table(art)))
    d.fig(
        "grid_search.png",
        figures.search_figure(art.search, art.selected, PAPER["hidden"], opts),
        "Grid search over the hidden size. (a) Validation accuracy, mean ± sd over seeds (dots: single seeds; "
        "triangles: seeds below the axis); the green line is the selected size, the dotted one the paper's. "
        + (
            "(b) Effective number of parameters γ of the BR fits against all parameters. "
            if "gamma" in art.search
            else ""
        )
        + "Last panel: wall time of one fit.",
    )
    sel_t = tables.selection_table(art)
    if sel_t is not None:
        d.add(Heading(3, "Selection in closed loop", "selection"))
        d.add(
            Para(
                "A network is chosen by how it drives the converter, not by an offline score: every candidate "
                "runs in the evaluate stage's closed loop on validation scenarios that no verdict of this report "
                "uses, beside the expert, and is compared with it segment by segment. Margins, fixed before any "
                f"result was seen: {md_text(imitation.Margins.of(cx.margins or {}).describe())}."
            )
        )
        d.add(Tab(sel_t))
    if art.closed_loop is not None and len(art.closed_loop):
        cl = art.closed_loop
        fin = cl[np.isfinite(cl["worst_use"].to_numpy(dtype=float))]
        corr = (
            fin["val_accuracy"].corr(np.log10(fin["worst_use"].clip(lower=1e-3)))
            if len(fin) > 2
            else float("nan")
        )
        d.fig(
            "selection_scatter.png",
            figures.selection_scatter(cl, opts),
            f"Every candidate ({len(cl)} fits: the grid's at the search budget, circles; the closed-loop rule's "
            "at the training budget, squares): validation accuracy against the worst margin use in closed loop "
            f"(log scale; ≤ 1 meets every margin). {int(cl['passed'].sum())} of {len(cl)} meet the margins; "
            f"correlation of accuracy with log margin use over the {len(fin)} finite ones: {fmt_num(corr, 2)}.",
        )
    fs_t = tables.feature_set_table(art)
    if fs_t is not None:
        d.add(Heading(3, "Is the expert's decision a function of the inputs?", "feature-sets"))
        d.add(Tab(fs_t))


def _models_section(d: _Doc, i: _Inputs) -> None:
    art, opts = i.art, i.opts
    d.add(Heading(2, "5. Trained networks", "models"))
    d.add(Tab(tables.models_table(art)))
    for t in (tables.replicates_table(art), tables.split_table(art)):
        if t is not None:
            d.add(Tab(t))
    d.fig(
        "confusion.png",
        figures.confusion_figure(art.train, opts),
        "Confusion matrices on the test split in the paper's style (Fig. 6): rows are the network's output, "
        "columns the MPC's decision; each cell gives the count and its share of all samples; the grey margins "
        "give the share correct (green) and wrong (red) per class; the bottom-right cell is the accuracy.",
    )
    if art.history is not None and len(art.history):
        br = art.train.get("br", {})
        h = art.history
        d.fig(
            "br_history.png",
            figures.history_figure(h, br.get("n_params"), opts),
            f"Training history of the BR network ({len(h)} epochs recorded, stop: {md_text(br.get('stop_reason', '?'))}): "
            f"(a) data mean squared error, final {fmt_num(float(h['mse'].iloc[-1]), 4)}; (b) effective number of "
            f"parameters γ, final {fmt_num(float(h['gamma'].iloc[-1]), 1)} of {md_text(br.get('n_params', '?'))}.",
        )


def _decision_section(d: _Doc, i: _Inputs) -> None:
    art, cx, opts, dms, traj = i.art, i.cx, i.opts, i.dms, i.traj
    d.add(Heading(2, "6. Decision map: where the networks and the MPC disagree", "decision"))
    png, note = figures.decision_figure(dms, art.samples, traj, opts)
    dm = dms[0][1]
    d.fig(
        "decision_map.png",
        png,
        f"Switch decisions on {len(dm.v)} × {len(dm.i)} grids of (v, i) at Vref = {dm.vref_v:g} V, "
        f"load {dm.load_ohm:g} Ω, Vin = {dm.vin_v:g} V: the MPC called as in closed loop, the networks through "
        "the closed-loop ANN controller. Top: the range of the training data; bottom: the operating region "
        f"(the range of the training samples within ±{fmt_num(100 * cx.band, 0)} % of Vref). Red/orange cells are "
        "disagreements (shares are of the grid area); grey dots are the "
        "training samples at this Vref (all load levels), the green line the MPC's closed-loop start-up. "
        + note
        + ".",
    )


def _closed_loop_section(d: _Doc, i: _Inputs) -> None:
    art, ev, cx, opts = i.art, i.ev, i.cx, i.opts
    d.add(Heading(2, "7. Closed loop", "closed-loop"))
    d.add(
        Para(
            f"Controllers evaluated: {', '.join(md_code(c) for c in ev.controllers)}. Metrics follow "
            f"`boostnet.metrics` (settling in a ±{fmt_num(100 * cx.band, 0)} % band, steady state = the last "
            f"{fmt_num(1e3 * cx.steady_window_s, 0)} ms of each segment; ripple, slow oscillations and "
            f"each segment's 'regulates' over its last {fmt_num(1e3 * cx.osc_window_s, 0)} ms, at most half "
            "the segment). ⚠ marks diverged runs and runs that fail to boost."
        )
    )
    d.add(Tab(tables.controller_legend_table(ev, art)))
    d.add(Tab(tables.regulation_table(ev, cx.band)))
    mg = tables.stability_table(ev, cx.band)
    if mg is not None:
        d.add(Heading(3, "DC-microgrid loads and sources", "microgrid"))
        pl = cx.plant
        d.add(Para(MICROGRID_TEXT.format(c_mf=f"{1e3 * float(pl['c_f']):g} mF", **_cpl_pole(pl))))
        d.add(Tab(mg))
    for s in [s for s in PAPER_SCENARIOS if s in ev.scenarios and ev.shipped(s)]:
        d.add(Heading(3, f"{s} (paper {PAPER_FIGURE[s]})", f"sc-{s}"))
        if (art.traces["scenario"] == s).any():
            png, note = figures.trace_figure(art.traces, ev, s, opts)
            d.fig(
                f"traces_{s}.png",
                png,
                f"{s}: output voltage and inductor current of every controller (top: whole run; below: zooms "
                "(a), (b), … on the shaded windows). " + note,
            )
        d.add(Tab(tables.scenario_metrics_table(ev, s, band=cx.band)))
    others = [s for s in ev.scenarios if s not in PAPER_SCENARIOS or not ev.shipped(s)]
    if others:
        d.add(Heading(3, "Further scenarios", "further"))
        used = {f"traces_{s}.png" for s in PAPER_SCENARIOS}
        for s in others:
            if s in PAPER_SCENARIOS:  # a paper name on other content: shown, but not as the paper's
                d.add(Para(f"Not the paper's scenario: {ev.foreign(s)}."))
            if (art.traces["scenario"] == s).any():
                png, note = figures.compact_trace_figure(art.traces, ev, s, opts)
                desc = ev.scenario[s].d.get("description") or ""
                name = f"traces_{safe_file_name(s)}.png"
                while name in used:  # two names that map to one file name ("a+b", "a_b")
                    name = name[: -len(".png")] + "_.png"
                used.add(name)
                d.fig(
                    name,
                    png,
                    f"{md_text(s)}: " + (f"{md_text(desc)}. " if desc else "") + "Output voltage (left) and "
                    "inductor current (right) of every controller over the whole run. " + note,
                )
            d.add(Tab(tables.scenario_metrics_table(ev, s, paper=False, band=cx.band)))


def _bench_section(d: _Doc, i: _Inputs) -> None:
    art = i.art
    if art.bench_md or art.extra_figures:
        d.add(Heading(2, "8. Benchmarks", "bench"))
        if art.bench_md:
            lines = art.bench_md.splitlines()
            if lines and lines[0].startswith("# "):  # its own title: this section's heading replaces it
                lines = lines[1:]
            d.add(Raw("\n".join(lines), art.reports_dir, demote=1))
        for p, rel, png in _extra_figures(art)[0]:
            d.fig(
                p.name,
                png,
                f"Decision cost of the MPC (from the benchmarks, {md_code(rel)}).",
                path=rel,
                external=True,
            )


def _general_section(d: _Doc, i: _Inputs) -> None:
    art, opts = i.art, i.opts
    from .general import general_blocks  # issue 9: only when <data_dir>/dagger/ exists (make general)

    for blk in general_blocks(art, opts):
        if isinstance(blk, Fig):
            d.fig(blk.name, blk.png, blk.caption)
        else:
            d.add(blk)


def _checks_section(d: _Doc, i: _Inputs) -> None:
    art, ev, prov = i.art, i.ev, i.prov
    checks = artifact_checks(art, ev) + [
        md_text(x) for x in _extra_figures(art)[1] + _dropped_images(d.blocks)
    ]
    checks += [md_text(x) for x in prov]
    d.add(Heading(2, "9. Artifact checks", "checks"))
    d.add(Bullets(checks) if checks else Para("All cross-checks between the artifacts agree."))


def _environment_section(d: _Doc, i: _Inputs) -> None:
    env = i.env
    d.add(Heading(2, "10. Environment", "env"))
    d.add(Tab(tables.environment_table(env)))


SECTIONS = (
    _front_section,
    _claims_section,
    _errata_section,
    _dataset_section,
    _search_section,
    _models_section,
    _decision_section,
    _closed_loop_section,
    _bench_section,
    _general_section,
    _checks_section,
    _environment_section,
)


def _blocks(art, ev, claims, cx, opts, dms, traj, env, prov=()):
    """The report, section by section (each a function of its own inputs), numbered."""
    d, i = _Doc(), _Inputs(art, ev, claims, cx, opts, dms, traj, env, prov)
    for section in SECTIONS:
        section(d, i)
    return number_sections(d.blocks)


def number_sections(blocks: list) -> list:
    """Number the level-2 headings in order (optional sections such as the benchmarks or the DAgger
    part come and go, so the written numbers are only placeholders)."""
    k = 0
    for b in blocks:
        if isinstance(b, Heading) and b.level == 2:
            k += 1
            b.text = f"{k}. " + re.sub(r"^\d+\.\s+", "", b.text)
    return blocks


__all__ = ["ANN", "TITLE", "Report", "build_report", "flat_metrics", "options"]
