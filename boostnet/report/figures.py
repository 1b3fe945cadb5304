"""Report figures (matplotlib, Agg, no pyplot state); each returns PNG bytes and caption notes.

PNGs are deterministic: same data -> same bytes (no 'Software' metadata, no timestamps). Each
figure is a :class:`~matplotlib.figure.Figure` drawn on its own Agg canvas: importing this module
never switches matplotlib's backend (a notebook's inline plots keep working after
``trial.figure()``).
"""

from __future__ import annotations

import io as _io

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import FuncFormatter, NullFormatter

from .render import clean
from .view import PAPER_FIGURE, EvalView, label


def plain(s) -> str:
    """A name from data as matplotlib text: one line, and "$" literal (it would start mathtext, and a
    malformed formula raises while the figure is drawn)."""
    return clean(s).replace("$", r"\$")


RC = {
    "font.size": 10,
    "axes.titlesize": 10.5,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "figure.facecolor": "white",
    "axes.facecolor": "white",
    "savefig.facecolor": "white",
    "path.simplify": True,
    "svg.hashsalt": "boostnet",
}

STYLE = {  # controller -> line style; the MPC thick underneath so that a matching ANN shows on top
    "mpc": {"color": "black", "ls": "-", "lw": 2.4, "zorder": 3},
    "ann_br": {"color": "tab:blue", "ls": "--", "lw": 1.6, "zorder": 6},
    "ann_mlp": {"color": "tab:orange", "ls": ":", "lw": 1.9, "zorder": 7},
    "pi_paper": {"color": "tab:red", "ls": "-", "lw": 1.1, "zorder": 2},
    "pi_tuned": {"color": "tab:purple", "ls": "-", "lw": 1.3, "zorder": 4},
    "fixed_duty": {"color": "0.55", "ls": "-.", "lw": 1.1, "zorder": 1},
}
MODEL_COLOR = {"br": "tab:blue", "mlp": "tab:orange"}


def style(c: str, k: int = 0) -> dict:
    if c in STYLE:
        return STYLE[c]
    return {"color": f"C{(k + 6) % 10}", "ls": "-", "lw": 1.2, "zorder": 2}


def png(fig: Figure, dpi: int) -> bytes:
    FigureCanvasAgg(fig)  # its own canvas: no pyplot, no backend switch
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None}, bbox_inches="tight", pad_inches=0.08)
    return buf.getvalue()


def _pad(lo, hi, frac=0.04, min_span=1e-6):
    span = max(hi - lo, min_span)
    return lo - frac * span, hi + frac * span


def _finite(x):
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x)]


# ---------------------------------------------------------------------------------------------
# Fig. 1: closed-loop traces of one scenario
# ---------------------------------------------------------------------------------------------
def _runs(traces, ev: EvalView, scenario: str) -> tuple[list[str], dict]:
    """The controllers of ``scenario`` (report order, then the rest) and each one's
    (t_s, vc_v, il_a, vref_v) arrays in time order, non-finite values as NaN."""
    d = traces[traces["scenario"] == scenario]
    present = set(d["controller"].unique())  # (a set of the column itself iterates row by row)
    ctrls = [c for c in ev.controllers if c in present]
    ctrls += sorted(present - set(ctrls))
    runs = {}
    for c in ctrls:
        r = d[d["controller"] == c].sort_values("t_s")
        runs[c] = tuple(
            np.where(np.isfinite(a), a, np.nan)
            for a in (r[k].to_numpy(dtype=float) for k in ("t_s", "vc_v", "il_a", "vref_v"))
        )
    return ctrls, runs


def trace_figure(traces, ev: EvalView, scenario: str, opts: dict) -> tuple[bytes, str]:  # noqa: C901 (tools/complexity.txt)
    ctrls, runs = _runs(traces, ev, scenario)
    sc = ev.scenario[scenario]
    t_end = max(float(np.nanmax(r[0])) for r in runs.values())
    vref_all = np.concatenate([_finite(r[3]) for r in runs.values()])
    vref_max = float(vref_all.max()) if vref_all.size else float("nan")
    vref_typ = float(np.median(vref_all)) if vref_all.size else float("nan")

    # main axis limits: clip runaway runs so that the regulating controllers stay readable
    v_all = np.concatenate([_finite(r[1]) for r in runs.values()])
    v_cap = opts["clip_v_factor"] * vref_max
    v_lo = max(0.0, float(v_all.min())) if v_all.size else 0.0
    v_max = max(float(v_all.max()) if v_all.size else 1.0, vref_max)
    v_lim = _pad(v_lo, v_max)
    if v_lim[1] > v_cap:  # clipped: the axis ends exactly at the stated cap
        v_lim = (_pad(v_lo, v_cap)[0], v_cap)
    peaks_i = {c: float(_finite(r[2]).max()) if _finite(r[2]).size else float("nan") for c, r in runs.items()}
    fin_peaks = [p for p in peaks_i.values() if np.isfinite(p)]
    i_cap = opts["clip_i_factor"] * float(np.median(fin_peaks)) if fin_peaks else 1.0
    i_all = np.concatenate([_finite(r[2]) for r in runs.values()])
    i_lo = min(0.0, float(i_all.min()) if i_all.size else 0.0)
    i_lim = _pad(i_lo, max(fin_peaks) if fin_peaks else 1.0)
    if i_lim[1] > i_cap:
        i_lim = (_pad(i_lo, i_cap)[0], i_cap)

    off_v = {
        c: float(_finite(r[1]).max())
        for c, r in runs.items()
        if _finite(r[1]).size and _finite(r[1]).max() > v_lim[1]
    }
    off_i = {c: p for c, p in peaks_i.items() if np.isfinite(p) and p > i_lim[1]}

    # zoom windows: around each event, or start-up and steady state without events
    events = [t for t in sc.event_times() if t < t_end]
    if events:
        nxt = events[1:] + [t_end]
        dt = float(np.median(np.diff(runs[ctrls[0]][0]))) if len(runs[ctrls[0]][0]) > 1 else 0.0
        windows = [
            (
                max(0.0, te - opts["zoom_pre_s"]),
                min(te + opts["zoom_post_s"], tn - dt),
                te,
                sc.event_label(te),
            )
            for te, tn in zip(events, nxt)
        ]  # each zoom ends before the next event
    else:
        settle = [ev.get(c, scenario, 0, "settling_time_s") for c in ("mpc", "ann_br", "ann_mlp")]
        settle = [s for s in settle if np.isfinite(s)]
        # a run that starts settled (settling time 0) still gets a window of its own
        t_up = min(t_end, 1.6 * max(settle)) if settle and max(settle) > 0 else 0.25 * t_end
        sw = opts["steady_window_s"]
        windows = [
            (0.0, t_up, None, "start-up"),
            (t_end - sw, t_end, None, f"steady state, last {sw * 1e3:g} ms"),
        ]
    k = len(windows)
    letters = [f"({chr(97 + j)})" for j in range(k)]

    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(11, 9.2))
        gs = fig.add_gridspec(4, k, height_ratios=[3.0, 2.1, 2.4, 2.1], hspace=0.55, wspace=0.28)
        axv = fig.add_subplot(gs[0, :])
        axi = fig.add_subplot(gs[2, :], sharex=axv)
        zv = [fig.add_subplot(gs[1, j]) for j in range(k)]
        zi = [fig.add_subplot(gs[3, j]) for j in range(k)]
        handles = []
        for n, c in enumerate(ctrls):
            t, v, i, _ = runs[c]
            st = style(c, n)
            lab = plain(c)
            if c in off_v or c in off_i:
                bits = ([f"peak {off_v[c]:.0f} V"] if c in off_v else []) + (
                    [f"{off_i[c]:.0f} A"] if c in off_i else []
                )
                lab += f" ({', '.join(bits)}: off scale)"
            if ev.diverged(c, scenario):
                lab += " – diverged"
            for ax, y in ((axv, v), (axi, i)):
                ax.plot(t, y, color=st["color"], ls=st["ls"], lw=st["lw"], zorder=st["zorder"])
            for j, (a, b, _, _) in enumerate(windows):
                m = (t >= a) & (t <= b)
                for ax, y in ((zv[j], v), (zi[j], i)):
                    ax.plot(t[m], y[m], color=st["color"], ls=st["ls"], lw=st["lw"], zorder=st["zorder"])
            handles.append(Line2D([], [], color=st["color"], ls=st["ls"], lw=st["lw"], label=lab))
        t0, _, _, r0 = runs[ctrls[0]]
        axv.plot(t0, r0, color="tab:green", lw=0.9, ls=(0, (4, 2)), zorder=8)
        for j, (a, b, _, _) in enumerate(windows):
            m = (t0 >= a) & (t0 <= b)
            zv[j].plot(t0[m], r0[m], color="tab:green", lw=0.9, ls=(0, (4, 2)), zorder=8)
        handles.append(Line2D([], [], color="tab:green", lw=0.9, ls=(0, (4, 2)), label="Vref"))

        axv.set_ylim(*v_lim)
        axi.set_ylim(*i_lim)
        axv.set_xlim(0, t_end)
        axv.set_ylabel("output voltage $v_C$ (V)")
        axi.set_ylabel("inductor current $i_L$ (A)")
        axi.set_xlabel("time t (s)")
        for ax in (axv, axi):
            for a, b, te, _ in windows:
                ax.axvspan(a, b, color="0.85", alpha=0.5, lw=0, zorder=0)
                if te is not None:
                    ax.axvline(te, color="0.3", lw=0.8, ls=":", zorder=1)
        for j, (a, b, _, _) in enumerate(windows):
            axv.text(0.5 * (a + b), v_lim[1], letters[j], ha="center", va="bottom", fontsize=9, clip_on=False)

        # zoom limits: the data in the window, within +-zoom_clip of the window's references (from
        # its lowest to its highest Vref: a 95 -> 100 V step shows both) / the main limits
        off_zoom = set()
        for j, (a, b, te, lab) in enumerate(windows):
            r_win = _finite(r0[(t0 >= a) & (t0 <= b)])
            r_lo, r_hi = (float(r_win.min()), float(r_win.max())) if r_win.size else (vref_typ, vref_typ)
            z_lo, z_hi = r_lo - opts["zoom_clip"] * r_lo, r_hi + opts["zoom_clip"] * r_hi
            vs, is_ = [], []
            for c in ctrls:
                t, v, i, _ = runs[c]
                m = (t >= a) & (t <= b)
                vv, ii = _finite(v[m]), _finite(i[m])
                if vv.size and (vv.max() > z_hi or vv.min() < z_lo) and lab != "start-up":
                    off_zoom.add(c)
                    vv = vv[(vv <= z_hi) & (vv >= z_lo)]
                vs.append(vv)
                is_.append(ii[(ii >= i_lim[0]) & (ii <= i_lim[1])])
            vs, is_ = np.concatenate(vs + [np.array([r_lo, r_hi])]), np.concatenate(is_)
            if not is_.size:
                is_ = np.array(i_lim)
            if lab == "start-up":
                zv[j].set_ylim(*v_lim)
            else:
                zv[j].set_ylim(*_pad(vs.min(), vs.max(), 0.1, 2e-3 * vref_typ))
            zi[j].set_ylim(*(i_lim if lab == "start-up" else _pad(is_.min(), is_.max(), 0.08, 0.2)))
            title = f"{letters[j]} {lab}" + (f" at {te:g} s" if te is not None else "")
            zv[j].set_title(title, fontsize=9.5)
            zv[j].set_xlim(a, b)
            zi[j].set_xlim(a, b)
            zi[j].set_xlabel("t (s)")
            if te is not None:
                for ax in (zv[j], zi[j]):
                    ax.axvline(te, color="0.3", lw=0.8, ls=":")
            zv[j].ticklabel_format(axis="y", useOffset=False)
        zv[0].set_ylabel("$v_C$ (V)")
        zi[0].set_ylabel("$i_L$ (A)")
        fig_ref = PAPER_FIGURE.get(scenario)
        fig.suptitle(
            plain(scenario)
            + (f" (paper {fig_ref})" if fig_ref else "")
            + ": output voltage and inductor current",
            y=0.995,
            fontsize=11.5,
        )
        fig.legend(
            handles=handles,
            loc="upper center",
            ncol=min(4, len(handles)),
            bbox_to_anchor=(0.5, 0.965),
            frameon=False,
        )
        fig.subplots_adjust(top=0.88)
        data = png(fig, opts["dpi"])

    notes = []
    if off_v or off_i:
        notes.append(
            f"Voltage axis clipped at {v_lim[1]:.1f} V ({opts['clip_v_factor']:g} × Vref), current axis at "
            f"{i_lim[1]:.1f} A ({opts['clip_i_factor']:g} × the median controller peak); off scale: "
            + ", ".join(
                f"{c} (peak " + (f"{off_v[c]:.1f} V, " if c in off_v else "") + f"{peaks_i[c]:.1f} A)"
                for c in ctrls
                if c in off_v or c in off_i
            )
            + "."
        )
    if off_zoom:
        notes.append(
            f"Zooms after load and reference events show Vref ± {100 * opts['zoom_clip']:g} % (the start-up "
            "zoom shows the whole rise); "
            + ", ".join(sorted(off_zoom, key=ctrls.index))
            + (" leaves" if len(off_zoom) == 1 else " leave")
            + " that range there."
        )
    return data, " ".join(notes)


def _palette(data: bytes) -> bytes:
    """A PNG as 256 colours (line art: the same picture in a third of the bytes), deterministic."""
    from PIL import Image

    try:
        im = Image.open(_io.BytesIO(data)).convert("RGB")
    except (OSError, ValueError):  # not a picture png() drew (a stand-in for it): as it is
        return data
    q = im.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    buf = _io.BytesIO()
    q.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def compact_trace_figure(traces, ev: EvalView, scenario: str, opts: dict) -> tuple[bytes, str]:
    """A figure of one scenario for the report's further scenarios: the whole run, voltage left and
    current right, every controller, Vref dashed, events dotted; the axes clipped as in
    :func:`trace_figure` (off-scale controllers named in the caption note). As wide as the trace
    figures at the report's dpi, the legend in 9.5 pt; 256 colours, so that a dozen of them cost the
    report's size budget no more than the earlier 650 px ones did."""
    ctrls, runs = _runs(traces, ev, scenario)
    vref_all = np.concatenate([_finite(r[3]) for r in runs.values()])
    vref_max = float(vref_all.max()) if vref_all.size else 1.0
    v_all = np.concatenate([_finite(r[1]) for r in runs.values()])
    v_cap = opts["clip_v_factor"] * vref_max
    v_lo = max(0.0, float(v_all.min())) if v_all.size else 0.0
    v_lim = _pad(v_lo, min(max(float(v_all.max()) if v_all.size else 1.0, vref_max), v_cap))
    peaks = {c: float(_finite(r[2]).max()) if _finite(r[2]).size else float("nan") for c, r in runs.items()}
    fin = [p for p in peaks.values() if np.isfinite(p)]
    i_cap = opts["clip_i_factor"] * float(np.median(fin)) if fin else 1.0
    i_all = np.concatenate([_finite(r[2]) for r in runs.values()])
    i_lo = min(0.0, float(i_all.min()) if i_all.size else 0.0)
    i_lim = _pad(i_lo, min(max(fin) if fin else 1.0, i_cap))
    off = [
        c
        for c, r in runs.items()
        if (_finite(r[1]).size and _finite(r[1]).max() > v_lim[1])
        or (np.isfinite(peaks[c]) and peaks[c] > i_lim[1])
    ]
    t_end = max(float(np.nanmax(r[0])) for r in runs.values())
    events = [t for t in ev.scenario[scenario].event_times() if t < t_end]
    with matplotlib.rc_context({**RC, "legend.fontsize": 9.5}):
        fig = Figure(figsize=(11, 3.4))
        axv, axi = fig.subplots(1, 2)
        handles = []
        for n, c in enumerate(ctrls):
            t, v, i, _ = runs[c]
            st = style(c, n)
            lw = 0.75 * st["lw"]
            axv.plot(t, v, color=st["color"], ls=st["ls"], lw=lw, zorder=st["zorder"])
            axi.plot(t, i, color=st["color"], ls=st["ls"], lw=lw, zorder=st["zorder"])
            lab = (
                plain(c)
                + (" (off scale)" if c in off else "")
                + (" – diverged" if ev.diverged(c, scenario) else "")
            )
            handles.append(Line2D([], [], color=st["color"], ls=st["ls"], lw=lw, label=lab))
        t0, _, _, r0 = runs[ctrls[0]]
        axv.plot(t0, r0, color="tab:green", lw=0.8, ls=(0, (4, 2)), zorder=8)
        handles.append(Line2D([], [], color="tab:green", lw=0.8, ls=(0, (4, 2)), label="Vref"))
        for ax, lim, lab in ((axv, v_lim, "$v_C$ (V)"), (axi, i_lim, "$i_L$ (A)")):
            ax.set_ylim(*lim)
            ax.set_xlim(0, t_end)
            ax.set_ylabel(lab)
            ax.set_xlabel("t (s)")
            for te in events:
                ax.axvline(te, color="0.3", lw=0.7, ls=":", zorder=1)
        fig.suptitle(plain(scenario), fontsize=11, y=1.0)
        fig.legend(
            handles=handles,
            loc="upper center",
            ncol=min(7, len(handles)),
            bbox_to_anchor=(0.5, 0.93),
            frameon=False,
        )
        fig.subplots_adjust(top=0.78, wspace=0.16)
        data = _palette(png(fig, int(opts["dpi"])))
    note = (
        f"Axes clipped at {v_lim[1]:.1f} V and {i_lim[1]:.1f} A; off scale: "
        + ", ".join(f"{c} (peak {peaks[c]:.1f} A)" for c in off)
        + "."
        if off
        else ""
    )
    return data, note


# ---------------------------------------------------------------------------------------------
# Fig. 2: confusion matrices, paper style (MATLAB plotconfusion)
# ---------------------------------------------------------------------------------------------
GREEN, RED, GREY, BLUE = "#bfe5b5", "#f3c0b8", "#e4e4e4", "#c6d6ee"


def _cm_axes(ax, cm, title):
    (tn, fp), (fn, tp) = np.asarray(cm, dtype=float)
    n = tn + fp + fn + tp
    cell = {(0, 0): tn, (1, 0): fp, (0, 1): fn, (1, 1): tp}  # (output, target) -> count

    def pct(a, b):
        return 100 * a / b if b else float("nan")

    for o in range(3):
        for t in range(3):
            if o < 2 and t < 2:
                cnt = cell[(o, t)]
                ax.add_patch(Rectangle((t, o), 1, 1, fc=GREEN if o == t else RED, ec="black", lw=0.8))
                ax.text(
                    t + 0.5, o + 0.42, f"{int(cnt)}", ha="center", va="center", fontsize=11, weight="bold"
                )
                ax.text(t + 0.5, o + 0.66, f"{pct(cnt, n):.1f} %", ha="center", va="center", fontsize=9.5)
                continue
            if o < 2:  # row margin: output class o -> precision
                good, tot = cell[(o, o)], cell[(o, 0)] + cell[(o, 1)]
            elif t < 2:  # column margin: target class t -> recall
                good, tot = cell[(t, t)], cell[(0, t)] + cell[(1, t)]
            else:
                good, tot = tn + tp, n
            ax.add_patch(Rectangle((t, o), 1, 1, fc=BLUE if o == t == 2 else GREY, ec="black", lw=0.8))
            p = pct(good, tot)
            ax.text(
                t + 0.5,
                o + 0.42,
                f"{p:.1f} %" if np.isfinite(p) else "–",
                ha="center",
                va="center",
                fontsize=10,
                color="darkgreen",
                weight="bold" if o == t == 2 else "normal",
            )
            ax.text(
                t + 0.5,
                o + 0.66,
                f"{100 - p:.1f} %" if np.isfinite(p) else "–",
                ha="center",
                va="center",
                fontsize=9.5,
                color="firebrick",
            )
    ax.plot([2, 2], [0, 3], color="0.25", lw=2)
    ax.plot([0, 3], [2, 2], color="0.25", lw=2)
    ax.set_xlim(0, 3)
    ax.set_ylim(3, 0)
    ax.set_xticks([0.5, 1.5, 2.5], ["0 (OFF)", "1 (ON)", ""])
    ax.set_yticks([0.5, 1.5, 2.5], ["0 (OFF)", "1 (ON)", ""])
    ax.tick_params(length=0)
    ax.grid(False)
    ax.set_xlabel("target class (MPC decision)")
    ax.set_ylabel("output class (network)")
    ax.set_title(title)
    ax.set_aspect("equal")


def confusion_figure(train: dict, opts: dict) -> bytes:
    models = list(train)
    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(4.6 * len(models), 4.7))
        for j, m in enumerate(models):
            ax = fig.add_subplot(1, len(models), j + 1)
            cm = train[m]["confusion_matrix"]
            n = int(np.sum(cm))
            _cm_axes(ax, cm, f"{plain(m)}: test split, n = {n}")
        fig.tight_layout()
        return png(fig, opts["dpi"])


# ---------------------------------------------------------------------------------------------
# Fig. 3: grid search
# ---------------------------------------------------------------------------------------------
def search_figure(res, selected: dict, paper_hidden: int, opts: dict) -> bytes:
    models = [m for m in ("br", "mlp") if m in set(res["model"])] + sorted(set(res["model"]) - {"br", "mlp"})
    has_gamma = "gamma" in res and "n_params" in res and (res["model"] == "br").any()
    ncol = 3 if has_gamma else 2
    sel = int(selected["hidden"])
    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(4.0 * ncol + 1, 4.0))
        ax = fig.add_subplot(1, ncol, 1)
        lows, highs = [], []
        stats = {}
        for m in models:
            g = res[res["model"] == m].groupby("hidden")["val_accuracy"]
            mean, sd = 100 * g.mean(), 100 * g.std().fillna(0.0)
            stats[m] = (mean, sd)
            lows.append(float((mean - sd).min()))
            highs.append(float((mean + sd).max()))
        lo, hi = _pad(min(lows), min(100.0, max(highs)), 0.15, 0.2)
        hi = min(hi, 101.0)
        for k, m in enumerate(models):
            color = MODEL_COLOR.get(m, f"C{k + 2}")
            mean, sd = stats[m]
            h = mean.index.to_numpy()
            ax.fill_between(h, mean - sd, np.minimum(mean + sd, 100.0), color=color, alpha=0.18, lw=0)
            ax.plot(h, mean, "o-", color=color, ms=3.5, lw=1.5, label=f"{plain(m)}: mean ± sd over seeds")
            pts = res[res["model"] == m]
            y = 100 * pts["val_accuracy"].to_numpy()
            below = y < lo
            ax.scatter(pts["hidden"][~below], y[~below], s=9, color=color, alpha=0.45, lw=0)
            if below.any():
                ax.scatter(
                    pts["hidden"][below],
                    np.full(below.sum(), lo),
                    s=22,
                    marker="v",
                    color=color,
                    alpha=0.8,
                    lw=0,
                    clip_on=False,
                    label=f"{plain(m)}: seed below axis ({below.sum()})",
                )
        ax.axvline(
            sel, color="tab:green", lw=1.6, label=f"selected: {sel} ({plain(selected.get('rule', '?'))})"
        )
        ax.axvline(paper_hidden, color="0.3", lw=1.2, ls=":", label=f"paper: {paper_hidden}")
        ax.set_ylim(lo, hi)
        ax.set_xlabel("hidden neurons")
        ax.set_ylabel("validation accuracy (%)")
        ax.set_title("(a) validation accuracy")
        ax.legend(loc="lower right", fontsize=8)
        col = 2
        if has_gamma:
            ax = fig.add_subplot(1, ncol, col)
            col += 1
            b = res[res["model"] == "br"].groupby("hidden")
            gm, gs_, npar = b["gamma"].mean(), b["gamma"].std().fillna(0.0), b["n_params"].max()
            ax.fill_between(gm.index, gm - gs_, gm + gs_, color="tab:blue", alpha=0.18, lw=0)
            ax.plot(gm.index, gm, "o-", color="tab:blue", ms=3.5, label="γ, effective parameters (br)")
            ax.plot(npar.index, npar, "--", color="0.3", label="all parameters")
            ax.axvline(sel, color="tab:green", lw=1.6)
            ax.set_xlabel("hidden neurons")
            ax.set_ylabel("number of parameters")
            ax.set_title("(b) Bayesian regularisation: γ")
            ax.legend(loc="upper left", fontsize=8)
        ax = fig.add_subplot(1, ncol, col)
        for k, m in enumerate(models):
            color = MODEL_COLOR.get(m, f"C{k + 2}")
            g = res[res["model"] == m].groupby("hidden")["fit_time_s"].mean()
            ax.plot(g.index, g.to_numpy(), "o-", color=color, ms=3.5, label=plain(m))
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("hidden neurons")
        ax.set_ylabel("fit time per run (s)")
        ax.set_title(f"({chr(96 + col)}) cost of one fit")
        ax.legend(fontsize=8)
        fig.tight_layout()
        return png(fig, opts["dpi"])


# ---------------------------------------------------------------------------------------------
# Fig. 4: BR training history
# ---------------------------------------------------------------------------------------------
def history_figure(hist, n_params, opts: dict) -> bytes:
    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(10, 3.6))
        a1, a2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
        e = hist["epoch"].to_numpy()
        a1.semilogy(e, hist["mse"].to_numpy(), color="tab:blue", lw=1.4)
        a1.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
        a1.set_xlabel("epoch")
        a1.set_ylabel("data MSE (targets scaled to [−1, 1])")
        a1.set_title("(a) mean squared error of the data term")
        a2.plot(e, hist["gamma"].to_numpy(), color="tab:blue", lw=1.4, label="γ, effective parameters")
        if n_params is not None and np.isfinite(n_params):
            a2.axhline(n_params, color="0.3", ls="--", lw=1.1, label=f"all parameters ({int(n_params)})")
        a2.set_xlabel("epoch")
        a2.set_ylabel("number of parameters")
        a2.set_title("(b) effective number of parameters")
        a2.legend(loc="best", fontsize=8)
        fig.tight_layout()
        return png(fig, opts["dpi"])


# ---------------------------------------------------------------------------------------------
# Fig. 5: decision map
# ---------------------------------------------------------------------------------------------
CATS = ListedColormap(
    ["white", "#bcd7f0", "#e8604c", "#f5b041"]
)  # both OFF, both ON, ANN ON only, ANN OFF only


def decision_figure(maps, samples, trajectory, opts: dict) -> tuple[bytes, str]:
    """One row per (label, DecisionMap) - e.g. the full range and a zoom; columns MPC, then each network."""
    models = list(maps[0][1].ann)
    ncol = 1 + len(models)
    dm0 = maps[0][1]
    near = samples[np.isclose(samples["vref_v"], dm0.vref_v)]
    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(3.9 * ncol + 0.5, 3.5 * len(maps) + 0.8))
        for r, (rlab, dm) in enumerate(maps):
            ext = (dm.v[0], dm.v[-1], dm.i[0], dm.i[-1])
            inside = near[
                (near["vc_v"] >= dm.v[0])
                & (near["vc_v"] <= dm.v[-1])
                & (near["il_a"] >= dm.i[0])
                & (near["il_a"] <= dm.i[-1])
            ]
            pts = inside.iloc[:: max(1, len(inside) // 4000)]
            for j in range(ncol):
                ax = fig.add_subplot(len(maps), ncol, r * ncol + j + 1)
                if j == 0:
                    cat = dm.mpc.astype(float)
                    name = f"MPC (expert), {rlab}"
                else:
                    m = models[j - 1]
                    a = dm.ann[m]
                    cat = np.where(a == dm.mpc, dm.mpc, np.where(a == 1, 2, 3)).astype(float)
                    name = f"{plain(m)}: disagrees on {100 * dm.disagreement(m):.1f} % of the area"
                ax.imshow(
                    cat,
                    origin="lower",
                    extent=ext,
                    aspect="auto",
                    cmap=CATS,
                    vmin=-0.5,
                    vmax=3.5,
                    interpolation="nearest",
                )
                ax.contour(dm.v, dm.i, dm.mpc.astype(float), levels=[0.5], colors="black", linewidths=1.0)
                ax.scatter(pts["vc_v"], pts["il_a"], s=2, color="0.3", alpha=0.35, lw=0, rasterized=True)
                if trajectory is not None:
                    ax.plot(trajectory[0], trajectory[1], color="tab:green", lw=1.0)
                ax.set_xlim(dm.v[0], dm.v[-1])
                ax.set_ylim(dm.i[0], dm.i[-1])
                ax.grid(False)
                ax.set_title(name, fontsize=9.5)
                ax.set_xlabel("output voltage $v_C$ (V)")
                if j == 0:
                    ax.set_ylabel("inductor current $i_L$ (A)")
        handles = [
            Patch(fc="#bcd7f0", ec="0.5", label="switch ON (both)"),
            Patch(fc="white", ec="0.5", label="switch OFF (both)"),
            Patch(fc="#e8604c", label="network ON, MPC OFF"),
            Patch(fc="#f5b041", label="network OFF, MPC ON"),
            Line2D([], [], color="black", lw=1, label="MPC switching surface"),
            Line2D([], [], color="0.3", marker="o", ls="", ms=3, label="training samples at this Vref"),
            Line2D([], [], color="tab:green", lw=1, label="MPC closed loop, paper_normal"),
        ]
        top = 1 - 0.75 / fig.get_figheight()
        fig.tight_layout(rect=(0, 0, 1, top), h_pad=1.2)
        fig.legend(
            handles=handles[: 7 if trajectory is not None else 6],
            loc="lower center",
            ncol=4,
            frameon=False,
            bbox_to_anchor=(0.5, top - 0.01),
            fontsize=8.5,
        )
        fig.suptitle(
            f"Switch decisions at Vref = {dm0.vref_v:g} V, load {dm0.load_ohm:g} Ω, Vin = {dm0.vin_v:g} V",
            y=1 - 0.04 / fig.get_figheight(),
            va="top",
            fontsize=11,
        )
        data = png(fig, opts["dpi"])
    note = "; ".join(
        f"{m} disagrees with the MPC on "
        + " and ".join(f"{100 * dm.disagreement(m):.1f} % of the {lab}" for lab, dm in maps)
        for m in models
    )
    return data, note


__all__ = ["confusion_figure", "decision_figure", "history_figure", "label", "search_figure", "trace_figure"]


def selection_scatter(cl, opts: dict) -> bytes:
    """Every candidate: offline validation accuracy against its closed-loop margin use on the
    validation scenarios (search/closed_loop.parquet). Why offline scores are not enough."""
    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(9.5, 4.6))
        ax = fig.add_subplot(1, 1, 1)
        use = cl["worst_use"].to_numpy(dtype=float)
        finite = np.isfinite(use)
        top = max(10.0, float(np.nanmax(use[finite])) * 1.5) if finite.any() else 10.0
        y = np.where(finite, np.maximum(use, 1e-3), top)
        marker = {"grid": "o", "train_budget": "s"}
        for (model, phase), d in cl.groupby(["model", "phase"], sort=True):
            idx = d.index.to_numpy()
            ax.scatter(
                100 * d["val_accuracy"],
                y[idx],
                s=22,
                marker=marker.get(phase, "^"),
                color=MODEL_COLOR.get(model, "0.4"),
                alpha=0.7,
                lw=0,
                label=f"{plain(model)}, {'search budget' if phase == 'grid' else 'training budget'}",
            )
        ax.axhline(1.0, color="tab:green", lw=1.2, ls="--", label="margin use 1 (passes below)")
        if (~finite).any():
            ax.axhline(
                top, color="tab:red", lw=0.8, ls=":", label=f"diverged or never settles ({(~finite).sum()})"
            )
        ax.set_yscale("log")
        ax.set_xlabel("validation accuracy (%)")
        ax.set_ylabel("closed-loop margin use (worst check)")
        ax.set_title("Every candidate: offline accuracy against closed loop")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
        return png(fig, int(opts["dpi"]))
