"""The paper's claims beside the measured values, with verdicts computed from the numbers.

``PAPER`` holds the only hand-typed numbers of the report: quotes of the paper (the "paper"
column). ``TOLERANCES`` holds the stated acceptance margins: conf/config.yaml's ``report.tolerances``
(each explained there, each overridable). Every measured number comes from the artifacts.

Verdicts (:data:`VERDICT_RULES`, the report's first screen prints them):
* ``reproduced`` - the measured value meets the claim's rule within the stated tolerance;
* ``differs`` - the number misses the rule, but not against the claim: it errs on the claim's side
  (an accuracy above the paper's), the expert it imitates shares the deviation, or only one of the
  rule's two parts holds (the reason says which);
* ``not reproduced`` - the measurement contradicts the claim: its rule fails;
* ``not measured`` - no verdict: the artifacts needed for the check are absent or disagree with each
  other, or the scenario it needs is not the shipped one (a paper scenario counts only when evaluate
  recorded the sha256 of the shipped ``conf/scenario/<name>.yaml``: ``EvalView.foreign``);
* ``setup`` - the configuration alone fixes the claim's number or outcome (:data:`CONFIG_FIXED`):
  it is checked against that configuration, and there is nothing to reproduce. These are the
  claims whose number follows the scale (``scale=ci`` runs a shorter episode and a smaller grid),
  so they are ``setup`` at every scale, whether or not the configured value equals the paper's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from boostnet import imitation
from boostnet.text import plural

from .render import md_text
from .view import PAPER_SCENARIOS, EvalView, fmt_ohm

REPRODUCED, DIFFERS, NOT_REPRODUCED, NOT_MEASURED = "reproduced", "differs", "not reproduced", "not measured"
SETUP = "setup"  # a configuration fact (the data set's size, the split): checked, but nothing to reproduce
VERDICTS = (REPRODUCED, DIFFERS, NOT_REPRODUCED, NOT_MEASURED, SETUP)

#: Each verdict's rule in one line (the report's first screen; the claims table gives each claim's
#: own rule and tolerance).
VERDICT_RULES = {
    REPRODUCED: "the measured value meets the claim's rule (column *rule*) within its stated tolerance.",
    DIFFERS: (
        "the number misses the rule, but not against the claim: it errs on the claim's side, the expert "
        "shares the deviation, or only one of the rule's two parts holds (the reason says which)."
    ),
    NOT_REPRODUCED: "the measurement contradicts the claim: its rule fails.",
    NOT_MEASURED: (
        "no verdict: the artifacts the check needs are absent or disagree with each other, or the scenario "
        "is not the shipped one."
    ),
    SETUP: (
        "the configuration alone fixes the number (it follows the scale): checked against the config, "
        "nothing to reproduce."
    ),
}


#: Quotes of the paper (Khan et al., eGrid 2021) - the "paper" column, nothing else.
PAPER = {
    "confusion_matrix": [[6342, 825], [0, 22834]],  # Fig. 6 as printed, [[tn, fp], [fn, tp]]
    "accuracy_pct": 97.0,  # abstract and Sec. III: "about 97 %"
    "accuracy_fig_pct": 97.3,  # Fig. 6, overall confusion matrix
    "hidden": 15,  # Sec. III: grid search -> 15 neurons
    "split_pct": {"train": 60.0, "test": 20.0, "val": 20.0},  # Sec. III / Fig. 5
    "settle_ms": 20.0,  # Sec. IV, Fig. 7: "around 20 ms to reach the reference value"
    "reconnect_current_a": 4.9,  # Sec. IV, Fig. 8: current after reconnecting the load
}

#: The claims whose number or outcome the configuration fixes, whatever the converter, the expert or
#: the network do - verdict ``setup`` at every scale (the reason says whether the configured value is
#: the paper's). A claim whose number is behaviour on a configured stretch (the class balance, the
#: accuracy) is not one of them.
CONFIG_FIXED = {  # key: (what the configuration fixes, the config keys that fix it)
    "dataset_rows": ("the data set's size", "simulate.duration_s × plant.fs_hz + 1"),
    "split": ("the split's shares", "split.train, split.val, split.test"),
    "hidden": (f"the selected size where the grid lacks the paper's {PAPER['hidden']}", "search.hidden"),
}


def _conf_tolerances() -> dict:
    """``report.tolerances`` of conf/config.yaml, the margins' one declaration (each explained there;
    boostnet.pipeline.settings.Tolerances says what each may be)."""
    import yaml

    from boostnet.pipeline.paths import CONF_DIR

    return dict(yaml.safe_load((CONF_DIR / "config.yaml").read_text())["report"]["tolerances"])


#: Stated acceptance margins of the verdicts: the config's defaults, where a caller gives none.
TOLERANCES = _conf_tolerances()

ANN = "ann_br"  # the paper's network (Bayesian regularisation)


@dataclass(kw_only=True)
class Claim:
    """One row of the claims table: the paper's claim, its number beside the measured one, the rule
    and the verdict with its reason (keyword fields: nine strings are unreadable by position)."""

    key: str
    claim: str
    source: str
    paper: str
    measured: str
    criterion: str
    verdict: str
    reason: str = ""
    numbers: dict = field(default_factory=dict)


def fmt_num(x, nd=1, unit="") -> str:
    """A number for prose: NaN/inf shown as such, units appended."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    s = f"{x:,.{nd}f}".replace(",", " ")
    return f"{s} {unit}".rstrip() if unit else s


def paper_cm_numbers() -> dict:
    (tn, fp), (fn, tp) = PAPER["confusion_matrix"]
    n = tn + fp + fn + tp
    return {
        "total": n,
        "class0_pct": 100.0 * (tn + fp) / n,
        "class1_pct": 100.0 * (fn + tp) / n,
        "accuracy_pct": 100.0 * (tn + tp) / n,
    }


@dataclass
class Context:
    """What the checks read: artifacts, the evaluate view, and the configs the data was made with."""

    art: object
    ev: EvalView
    expert: dict
    plant: dict
    tol: dict
    band: float = 0.02
    steady_window_s: float = 0.01
    osc_window_s: float = 0.2
    margins: dict | None = None  # imitation.margins the network was selected with ("performs like")


def _missing(key, *, claim, source, paper, criterion, why) -> Claim:
    return Claim(
        key=key,
        claim=claim,
        source=source,
        paper=paper,
        measured="—",
        criterion=criterion,
        verdict=NOT_MEASURED,
        reason=why,
    )


# ---------------------------------------------------------------------------------------------
# the checks
# ---------------------------------------------------------------------------------------------
def _scale(cx: Context, sep: str = " (", end: str = ")") -> str:
    """`` (scale ci)`` for a reason's text, or "" where the data does not record its scale."""
    name = ((cx.art.simulate_meta.get("config") or {}).get("scale") or {}).get("name")
    return f"{sep}scale {md_text(name)}{end}" if name else ""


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
        at = f"at {fmt_num(fs / 1e3, 0, 'kHz')}{_scale(cx)}"
        if dur is None:
            how = f"the configured episodes{_scale(cx)}"
        elif k > 1:
            how = f"the {k} training episodes of {fmt_num(dur, 3, 's')} each {at}"
        else:
            how = f"the {fmt_num(dur, 3, 's')} training episode {at}"
        same = "the paper's" if rows == p["total"] else f"not the paper's {fmt_num(p['total'], 0)}"
        verdict, why = SETUP, f"{how} {'give' if k > 1 else 'gives'} {fmt_num(rows, 0)} samples, {same}"
    return Claim(
        key="dataset_rows",
        claim=claim,
        source="Fig. 6 (sum of the matrix)",
        paper=fmt_num(p["total"], 0),
        measured=fmt_num(rows, 0),
        criterion=crit,
        verdict=verdict,
        reason=why,
        numbers=nums,
    )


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
    return Claim(
        key="class_balance",
        claim="Class imbalance of the data set",
        source="Fig. 6",
        paper=f"{fmt_num(p['class0_pct'])} % / {fmt_num(p['class1_pct'])} %",
        measured=f"switch ON {fmt_num(on)} %, OFF {fmt_num(100 - on)} %",
        criterion=f"minority share within ±{fmt_num(tol)} pt",
        verdict=REPRODUCED if ok else DIFFERS,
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
    return Claim(
        key="split",
        claim="Random split train / test / validation",
        source="Sec. III, Fig. 5",
        paper=paper,
        measured=meas,
        criterion=f"a setting: split.* (the paper's within ±{fmt_num(tol)} pt or not)",
        verdict=verdict,
        reason="; ".join(x for x in (what, _neighbours(cx)) if x),
        numbers={"measured": pct["train"]},
    )


def _neighbours(cx: Context) -> str:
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
    if grid and PAPER["hidden"] not in grid and not ok:  # CONFIG_FIXED: no run of this grid selects it
        return Claim(
            key="hidden",
            claim=f"Grid search selects {PAPER['hidden']} hidden neurons",
            source="Sec. III",
            paper=str(PAPER["hidden"]),
            measured=str(h),
            criterion="equal (a setting where the grid lacks it)",
            verdict=SETUP,
            reason=f"the searched grid ({', '.join(map(str, grid))} neurons: search.hidden{_scale(cx, ', ', '')}) does not hold "
            f"{PAPER['hidden']}, so no run could select it; " + "; ".join(bits),
            numbers={"measured": h},
        )
    if PAPER["hidden"] in means.index:
        bits.append(f"{fmt_num(100 * means[PAPER['hidden']], 2)} % at {PAPER['hidden']}")
    return Claim(
        key="hidden",
        claim=f"Grid search selects {PAPER['hidden']} hidden neurons",
        source="Sec. III",
        paper=str(PAPER["hidden"]),
        measured=str(h),
        criterion="equal",
        verdict=REPRODUCED if ok else DIFFERS,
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
    if len(means) < 2 or d["seed"].nunique() < 2 or not np.isfinite(sds).any():
        return _missing(
            "search_resolves",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit,
            why="fewer than two sizes or one seed per size",
        )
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
    return Claim(
        key="search_resolves",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=REPRODUCED if ok else NOT_REPRODUCED,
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
        return _missing(
            "accuracy",
            claim="Accuracy of the BR network",
            source="abstract, Sec. III",
            paper=paper,
            criterion=crit,
            why="train/br was not produced",
        )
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
    return Claim(
        key="accuracy",
        claim=f"Accuracy of the BR network ≈ {fmt_num(PAPER['accuracy_pct'], 0)} %",
        source="abstract, Sec. III, Fig. 6",
        paper=paper,
        measured=f"{fmt_num(acc, 2)} % (hidden {md_text(br.get('hidden', '?'))})",
        criterion=crit,
        verdict=verdict,
        reason="; ".join(extra),
        numbers={"measured": acc},
    )


def c_settle(cx: Context) -> Claim:
    sc = "paper_normal"
    tol = cx.tol["settle_ms"]
    crit = f"|t − {fmt_num(PAPER['settle_ms'], 0)} ms| ≤ {fmt_num(tol, 0)} ms ({fmt_num(100 * cx.band, 0)} % band)"
    claim, src = f"Reaches Vref in ≈ {fmt_num(PAPER['settle_ms'], 0)} ms at start-up", "Sec. IV, Fig. 7"
    paper = f"≈ {fmt_num(PAPER['settle_ms'], 0)} ms"
    if not cx.ev.has(ANN, sc):
        return _missing(
            "settle",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit,
            why=f"{ANN} was not evaluated on {sc}",
        )
    if cx.ev.foreign(sc):
        return _missing("settle", claim=claim, source=src, paper=paper, criterion=crit, why=cx.ev.foreign(sc))
    t = 1e3 * cx.ev.get(ANN, sc, 0, "settling_time_s")
    t_mpc = 1e3 * cx.ev.get("mpc", sc, 0, "settling_time_s")
    rise = 1e3 * cx.ev.get(ANN, sc, 0, "rise_time_s")

    def ms(x):
        return f"{fmt_num(x)} ms" if np.isfinite(x) else "never settles"

    meas = f"{ms(t)} ({ANN}); MPC {ms(t_mpc)}; 10–90 % rise " + (
        f"{fmt_num(rise)} ms" if np.isfinite(rise) else "n/a"
    )
    if not np.isfinite(t):
        return Claim(
            key="settle",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=NOT_REPRODUCED,
            reason="never settles",
            numbers={"measured": t},
        )
    if abs(t - PAPER["settle_ms"]) <= tol:
        return Claim(
            key="settle",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=REPRODUCED,
            reason="",
            numbers={"measured": t},
        )
    s = cx.ev.scenario[sc]
    v0 = float((s.d.get("initial") or {}).get("vc_v", s.value_at("vin_v", 0.0)))
    vref, vin = s.value_at("vref_v", 0.0), s.value_at("vin_v", 0.0)
    energy = 0.5 * float(cx.plant["c_f"]) * (vref**2 - v0**2)
    power = energy / (1e-3 * PAPER["settle_ms"])
    reason = (
        f"charging C = {fmt_num(1e3 * float(cx.plant['c_f']), 0)} mF from {fmt_num(v0, 0)} to {fmt_num(vref, 0)} V stores "
        f"{fmt_num(energy, 0)} J: in {fmt_num(PAPER['settle_ms'], 0)} ms that is {fmt_num(power / 1e3)} kW, "
        f"≈ {fmt_num(power / vin, 0)} A from {fmt_num(vin, 0)} V"
    )
    if cx.expert.get("cost") == "current_reference" and "i_max_a" in cx.expert:
        reason += f"; the expert limits its current reference to {fmt_num(float(cx.expert['i_max_a']), 0)} A"
    reason = f"{fmt_num(t / PAPER['settle_ms'])} × the paper's time; " + reason
    return Claim(
        key="settle",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=NOT_REPRODUCED,
        reason=reason,
        numbers={"measured": t},
    )


def _shipped(cx: Context, scenarios) -> tuple[list[str], list[str]]:
    """(the shipped ones among ``scenarios``, why the others are left out: each reason once)."""
    why = list(dict.fromkeys(cx.ev.foreign(s) for s in scenarios if cx.ev.foreign(s)))
    return [s for s in scenarios if not cx.ev.foreign(s)], why


def _left_out(foreign: list[str]) -> list[str]:
    return [f"left out: {'; '.join(foreign)}"] if foreign else []


def _segment_where(sc, pred) -> int | None:
    for g in range(1, len(sc.event_times()) + 1):
        t = sc.segment_start(g)
        if pred(sc.value_at("load_ohm", t - 1e-9), sc.value_at("load_ohm", t)):
            return g
    return None


def fragile_note(cx: Context, distance: float, margin: float, unit: str) -> str:
    """A note for a verdict whose value lies within ``fragile_share`` of its margin from the boundary."""
    share = cx.tol.get("fragile_share", TOLERANCES["fragile_share"])
    if np.isfinite(distance) and abs(distance) < share * margin:
        return f"⚠ {fmt_num(abs(distance), 2)} {unit} from flipping (under {fmt_num(100 * share, 0)} % of the margin)"
    return ""


def _transient_text(ev: EvalView, c: str, sc: str, g: int) -> str:
    """One controller's transient at segment ``g``: beyond its own final value, settling to it."""
    tr = ev.get(c, sc, g, "transient_pct")
    vf = ev.vref(sc, g) + ev.get(c, sc, g, "steady_state_error_v")
    ts = ev.get(c, sc, g, "settling_final_s")
    cyc = " limit cycle" if ev.get(c, sc, g, "limit_cycle") == 1.0 else ""
    return f"{c} {fmt_num(tr, 2)} % to {fmt_num(vf, 2, 'V')} in {fmt_num(1e3 * ts, 1, 'ms')}{cyc}"


def _transient_ok(cx: Context, c: str, sc: str, g: int) -> tuple[bool, str]:
    """(the segment's transient passes, why not): transient_pct within the tolerance, settled to its
    final value, no limit cycle, not diverged."""
    ev, tol = cx.ev, cx.tol["transient_pct"]
    tr = ev.get(c, sc, g, "transient_pct")
    if ev.diverged(c, sc):
        return False, f"{c} diverges"
    if ev.get(c, sc, g, "limit_cycle") == 1.0:
        return False, f"{c} limit-cycles (period {fmt_num(1e3 * ev.get(c, sc, g, 'osc_period_s'), 1, 'ms')})"
    if not np.isfinite(ev.get(c, sc, g, "settling_final_s")):
        return False, f"{c} does not settle to a final value in the segment"
    if not (np.isfinite(tr) and tr <= tol):
        return False, f"{c} leaves the span to its final value by {fmt_num(tr, 2)} % > {fmt_num(tol)} %"
    return True, ""


TRANSIENT_RULE = (
    "transient beyond the move to its own final value ≤ {tol} % of Vref, settles to it, no limit cycle"
)


def _transient_claim(cx: Context, key, *, claim, src, paper, sc, pred, what, explain) -> Claim:
    """The "no transient" rule at the first load change ``pred`` of ``sc`` (TOLERANCES transient_pct);
    ``explain(g)`` gives the reason of a pass, from the trace's figures."""
    tol = cx.tol["transient_pct"]
    crit = TRANSIENT_RULE.format(tol=fmt_num(tol))
    event = _load_event(
        cx, key, claim=claim, source=src, paper=paper, criterion=crit, sc=sc, pred=pred, what=what
    )
    if isinstance(event, Claim):
        return event
    _, g = event
    tr = cx.ev.get(ANN, sc, g, "transient_pct")
    meas = _transient_text(cx.ev, ANN, sc, g)
    if cx.ev.has("mpc", sc):
        meas += "; MPC " + _transient_text(cx.ev, "mpc", sc, g).removeprefix("mpc ")
    ok, why = _transient_ok(cx, ANN, sc, g)
    if ok:
        reason = "; ".join(x for x in (explain(g), fragile_note(cx, tol - tr, tol, "pt")) if x)
    else:
        reason = "; ".join(x for x in (why, _startup_note(cx, sc)) if x)
    return Claim(
        key=key,
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=REPRODUCED if ok else NOT_REPRODUCED,
        reason=reason,
        numbers={"measured": tr},
    )


def _startup_note(cx: Context, sc: str) -> str:
    """Why an event test is moot: the ANN never reached the band at start-up in this scenario."""
    if cx.ev.has(ANN, sc) and not np.isfinite(cx.ev.get(ANN, sc, 0, "settling_time_s")):
        return f"{ANN} never reaches the ±{fmt_num(100 * cx.band, 0)} % band at start-up, so the event finds it already off"
    return ""


def _load_event(cx: Context, key, *, claim, source, paper, criterion, sc: str, pred, what: str):
    """(scenario view, segment) of the first load change ``pred(before, after)`` in ``sc`` as the ANN
    ran it, or the missing-evidence Claim saying why there is none."""
    if not cx.ev.has(ANN, sc) or sc not in cx.ev.scenario:
        return _missing(
            key,
            claim=claim,
            source=source,
            paper=paper,
            criterion=criterion,
            why=f"{ANN} was not evaluated on {sc}",
        )
    if cx.ev.foreign(sc):
        return _missing(
            key, claim=claim, source=source, paper=paper, criterion=criterion, why=cx.ev.foreign(sc)
        )
    s = cx.ev.scenario[sc]
    g = _segment_where(s, pred)
    if g is None:
        return _missing(
            key, claim=claim, source=source, paper=paper, criterion=criterion, why=f"{sc} has no {what}"
        )
    return s, g


def _resting_text(cx: Context, c: str, sc: str, g: int) -> str:
    e = cx.ev.get(c, sc, g, "steady_state_error_v")
    return f"{fmt_num(cx.ev.vref(sc, g) + e, 2, 'V')} ({'+' if e >= 0 else ''}{fmt_num(e, 2, 'V')})"


def c_disconnect(cx: Context) -> Claim:
    sc = "paper_load_disconnect"

    def explain(g):
        ts = cx.ev.get(ANN, sc, g, "settling_final_s")
        mpc = f" (the MPC's: {_resting_text(cx, 'mpc', sc, g)})" if cx.ev.has("mpc", sc) else ""
        tr = cx.ev.get(ANN, sc, g, "transient_pct")
        return (
            f"from the trace: with no load the output moves in {fmt_num(1e3 * ts, 1, 'ms')} to "
            f"{_resting_text(cx, ANN, sc, g)}, the controller's no-load resting point{mpc}, and stays there, "
            f"passing it by {fmt_num(tr, 2)} % of Vref on the way: no spike of the inductor's energy; "
            "the offset is its own row"
        )

    return _transient_claim(
        cx,
        "disconnect",
        claim="No transient when the load is disconnected",
        src="Sec. IV, Fig. 8",
        paper="no transient",
        sc=sc,
        pred=lambda a, b: math.isfinite(a) and math.isinf(b),
        what="load disconnection",
        explain=explain,
    )


def c_reconnect_transient(cx: Context) -> Claim:
    sc = "paper_load_disconnect"

    def explain(g):
        dip = cx.ev.get(ANN, sc, g, "undershoot_pct")
        return f"the dip below Vref is {fmt_num(dip, 2)} % of Vref; the recovery times are beside the MPC's"

    return _transient_claim(
        cx,
        "reconnect_transient",
        claim="No transient when the load is reconnected",
        src="Sec. IV, Fig. 8",
        paper="no transient",
        sc=sc,
        pred=lambda a, b: math.isinf(a) and math.isfinite(b),
        what="load reconnection",
        explain=explain,
    )


def _load_change_segments(cx: Context) -> list[tuple[str, int, str]]:
    """(scenario, segment, label) of every load change of the shipped paper load scenarios."""
    out = []
    for sc in ("paper_load_disconnect", "paper_load_double"):
        if sc not in cx.ev.scenario or cx.ev.foreign(sc) or not cx.ev.has(ANN, sc):
            continue
        s = cx.ev.scenario[sc]
        for g in range(1, len(s.event_times()) + 1):
            t = s.segment_start(g)
            a, b = s.value_at("load_ohm", t - 1e-9), s.value_at("load_ohm", t)
            if a != b:
                out.append((sc, g, f"{sc.removeprefix('paper_load_')} {fmt_ohm(a)}→{fmt_ohm(b)}"))
    return out


def c_offset(cx: Context) -> Claim:
    """The steady-state offset after each load change, for the ANN and the MPC (issue 28, item 5)."""
    tol = cx.tol["offset_pct"]
    claim, src, paper = (
        "Keeps track of the reference after each load change",
        "Sec. IV, Figs. 8-9",
        "tracks Vref",
    )
    crit = f"|steady-state error| ≤ {fmt_num(tol)} % of Vref after every load change"
    segs = _load_change_segments(cx)
    if not segs:
        return _missing(
            "offset",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit,
            why=f"{ANN} was not evaluated on a shipped paper load scenario",
        )

    def worst(c):
        vals = [
            (abs(cx.ev.get(c, s, g, "steady_state_error_v")) / abs(cx.ev.vref(s, g)), s, g)
            for s, g, _ in segs
        ]
        vals = [v for v in vals if np.isfinite(v[0])]
        return max(vals) if len(vals) == len(segs) else (float("nan"), "", 0)

    def row(c):
        return f"{c} " + ", ".join(
            f"{lab} {'+' if (e := cx.ev.get(c, s, g, 'steady_state_error_v')) >= 0 else ''}{fmt_num(e, 2, 'V')}"
            for s, g, lab in segs
        )

    meas = row(ANN) + (
        f"; mpc {row('mpc').removeprefix('mpc ')}" if all(cx.ev.has("mpc", s) for s, _, _ in segs) else ""
    )
    w_ann, w_mpc = (
        worst(ANN)[0],
        worst("mpc")[0] if all(cx.ev.has("mpc", s) for s, _, _ in segs) else float("nan"),
    )

    def off_pct(c, s, g):
        return 100 * abs(cx.ev.get(c, s, g, "steady_state_error_v")) / abs(cx.ev.vref(s, g))

    # the segments where the ANN is off (a NaN counts as off); the MPC off at each of them too: the
    # ANN's offset is the expert's
    off = [(s, g, lab) for s, g, lab in segs if not off_pct(ANN, s, g) <= tol]
    has_mpc = all(cx.ev.has("mpc", s) for s, _, _ in segs)
    if not off:
        verdict, reason = REPRODUCED, fragile_note(cx, tol - 100 * w_ann, tol, "pt")
    elif has_mpc and all(off_pct("mpc", s, g) > tol for s, g, _ in off):
        verdict = DIFFERS
        reason = (
            f"the expert's own offset (MPC worst {fmt_num(100 * w_mpc, 2)} % of Vref): the MPC has no integral "
            f"action, and {ANN} imitates its droop; the transient rows judge the load changes without it"
        )
        if cx.expert.get("cost") == "current_reference" and cx.expert.get("load_feedforward") is False:
            reason += " (a current reference with a constant bias, expert.load_feedforward=false)"
    else:
        verdict = NOT_REPRODUCED
        alone = [lab for s, g, lab in off if not (has_mpc and off_pct("mpc", s, g) > tol)]
        reason = f"{ANN} off by more than {fmt_num(tol)} % where the MPC is not: " + ", ".join(alone)
    return Claim(
        key="offset",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=verdict,
        reason=reason,
        numbers={"measured": 100 * w_ann, "mpc": 100 * w_mpc},
    )


def _steady_mean(traces, controller, scenario, t0, t1, window, fn):
    d = traces[(traces["controller"] == controller) & (traces["scenario"] == scenario)]
    d = d[(d["t_s"] >= max(t0, t1 - window) - 1e-12) & (d["t_s"] < t1 - 1e-12)]
    vals = fn(d)
    vals = vals[np.isfinite(vals)]
    return float(np.mean(vals)) if len(vals) else float("nan")


def c_reconnect(cx: Context) -> Claim:
    sc = "paper_load_disconnect"
    tol = cx.tol["current_rel"]
    crit = f"load current within ±{fmt_num(100 * tol, 0)} %"
    claim, src = "Current after the load is reconnected", "Sec. IV, Fig. 8"
    paper = f"{fmt_num(PAPER['reconnect_current_a'], 1, 'A')}"
    event = _load_event(
        cx,
        "reconnect",
        claim=claim,
        source=src,
        paper=paper,
        criterion=crit,
        sc=sc,
        pred=lambda a, b: math.isinf(a) and math.isfinite(b),
        what="load reconnection",
    )
    if isinstance(event, Claim):
        return event
    s, g = event
    t0, t1 = s.segment_start(g), s.segment_end(g)
    r = s.value_at("load_ohm", t0)
    i_out = _steady_mean(
        cx.art.traces, ANN, sc, t0, t1, cx.steady_window_s, lambda d: (d["vc_v"] / d["load_ohm"]).to_numpy()
    )
    i_l = _steady_mean(cx.art.traces, ANN, sc, t0, t1, cx.steady_window_s, lambda d: d["il_a"].to_numpy())
    target = PAPER["reconnect_current_a"]
    meas = f"load {fmt_num(i_out, 2, 'A')}, inductor {fmt_num(i_l, 2, 'A')} (mean, {fmt_ohm(r)})"
    implied = cx.ev.vref(sc, g) / r
    ok_out = np.isfinite(i_out) and abs(i_out - target) <= tol * target
    # The output current follows from the voltage alone; the inductor's must carry that power
    # (a controller that holds v with hundreds of amps in the inductor does not regulate).
    vin = float(cx.plant.get("vin_v", 70.0))
    eff = cx.ev.vref(sc, g) * i_out / (vin * i_l) if np.isfinite(i_l) and i_l > 0 else float("nan")
    if ok_out and not (np.isfinite(eff) and eff >= cx.tol["efficiency_min"]):
        return Claim(
            key="reconnect",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit
            + f", inductor current carrying it (efficiency ≥ {fmt_num(100 * cx.tol['efficiency_min'], 0)} %)",
            verdict=NOT_REPRODUCED,
            reason=f"power balance off: output {fmt_num(i_out, 2, 'A')} at Vref from {fmt_num(i_l, 1, 'A')} in the inductor "
            f"(efficiency {fmt_num(100 * eff, 1)} %), so {ANN} does not regulate there",
            numbers={"measured": i_out},
        )
    if ok_out:
        return Claim(
            key="reconnect",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=REPRODUCED,
            reason=f"implied by regulation: any controller that holds Vref gives Vref/R = {fmt_num(implied, 2, 'A')} "
            f"here, so this tests only that {ANN} regulates after the reconnection",
            numbers={"measured": i_out},
        )
    note = _startup_note(cx, sc)
    return Claim(
        key="reconnect",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=DIFFERS,
        reason=f"Vref/R = {fmt_num(implied, 2, 'A')} at the output; the load current does not match"
        + (f"; {note}" if note else ""),
        numbers={"measured": i_out},
    )


def c_double(cx: Context) -> Claim:
    sc = "paper_load_double"

    def explain(g):
        ts = cx.ev.get(ANN, sc, g, "settling_final_s")
        return (
            f"the output moves in {fmt_num(1e3 * ts, 1, 'ms')} to {_resting_text(cx, ANN, sc, g)} at the doubled "
            "load and stays there; the offset is its own row"
        )

    return _transient_claim(
        cx,
        "double",
        claim="Voltage stable without distortion when the load doubles",
        src="Sec. IV, Fig. 9",
        paper="no distortion",
        sc=sc,
        pred=lambda a, b: b < a,
        what="load increase",
        explain=explain,
    )


def c_pi_overshoot(cx: Context, pi: str) -> Claim:
    sc = "paper_load_double"
    m = cx.tol["overshoot_margin_pt"]
    crit = f"PI overshoot ≥ ANN overshoot + {fmt_num(m)} pt, and PI regulates"
    claim = f"PI overshoots in voltage and current ({md_text(pi)})"
    src, paper = "Sec. IV, Fig. 9", "PI overshoots, ANN does not"
    if not (cx.ev.has(ANN, sc) and cx.ev.has(pi, sc)):
        return _missing(
            f"pi_overshoot_{pi}",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit,
            why=f"{ANN} or {md_text(pi)} was not evaluated on {sc}",
        )
    if cx.ev.foreign(sc):
        return _missing(
            f"pi_overshoot_{pi}", claim=claim, source=src, paper=paper, criterion=crit, why=cx.ev.foreign(sc)
        )
    os_pi, os_ann = (cx.ev.max_over_segments(c, sc, "overshoot_pct") for c in (pi, ANN))
    il_pi, il_ann = (cx.ev.max_over_segments(c, sc, "peak_il_a") for c in (pi, ANN))
    vref = cx.ev.vref(sc, 0)
    meas = (
        f"{md_text(pi)} {fmt_num(os_pi)} % (peak {fmt_num(vref * (1 + os_pi / 100), 1, 'V')}, {fmt_num(il_pi, 0, 'A')}); "
        f"{ANN} {fmt_num(os_ann, 2)} % ({fmt_num(il_ann, 0, 'A')})"
    )
    last = cx.ev.segments(sc)[-1] if cx.ev.segments(sc) else 0
    settles = np.isfinite(cx.ev.get(pi, sc, last, "settling_time_s")) and not cx.ev.diverged(pi, sc)
    nums = {"measured": os_pi}
    if not (np.isfinite(os_pi) and np.isfinite(os_ann) and os_pi >= os_ann + m):
        return Claim(
            key=f"pi_overshoot_{pi}",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=NOT_REPRODUCED,
            reason="; ".join(
                x
                for x in (
                    "the PI does not overshoot more than the ANN",
                    fragile_note(cx, os_pi - os_ann - m, m, "pt"),
                )
                if x
            ),
            numbers=nums,
        )
    if settles:
        note = fragile_note(cx, os_pi - os_ann - m, m, "pt")
        origin = f"margin {fmt_num(m)} pt: half the ±2 % band (Fig. 9 is not in the source to read a resolution from)"
        return Claim(
            key=f"pi_overshoot_{pi}",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=REPRODUCED,
            reason="; ".join(x for x in (note, origin) if x),
            numbers=nums,
        )
    why = (
        "diverges"
        if cx.ev.diverged(pi, sc)
        else (
            f"never settles (steady-state error {fmt_num(cx.ev.get(pi, sc, last, 'steady_state_error_v'), 1, 'V')} at the end)"
        )
    )
    return Claim(
        key=f"pi_overshoot_{pi}",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=DIFFERS,
        reason=f"it overshoots, but does not regulate this plant: it {why}",
        numbers=nums,
    )


def c_better_than_pi(cx: Context, pis: list[str]) -> Claim:
    claim, src, paper = "ANN performs better than PI under the load tests", "abstract, Sec. IV", "ANN better"
    crit = "lower IAE than every PI on every paper scenario"
    scs, foreign = _shipped(cx, [s for s in PAPER_SCENARIOS if cx.ev.has(ANN, s)])
    pairs = [(p, s) for p in pis for s in scs if cx.ev.has(p, s)]
    if not pairs:
        why = "; ".join(foreign) or f"no PI controller evaluated beside {ANN}"
        return _missing("better_than_pi", claim=claim, source=src, paper=paper, criterion=crit, why=why)
    worse, parts = [], []
    for p, s in pairs:
        a, b = cx.ev.sum_over_segments(ANN, s, "iae_vs"), cx.ev.sum_over_segments(p, s, "iae_vs")
        if not (np.isfinite(a) and (not np.isfinite(b) or a < b)):
            worse.append(f"{md_text(p)} on {s}")
    for p in pis:
        vals = [cx.ev.sum_over_segments(p, s, "iae_vs") for s in scs if cx.ev.has(p, s)]
        if vals:
            parts.append(
                f"{md_text(p)} {fmt_num(float(np.max(vals)), 2)}"
            )  # np.max: a NaN (diverged) shows, in any order
    ann = float(np.max([cx.ev.sum_over_segments(ANN, s, "iae_vs") for s in scs]))
    meas = f"worst IAE: {ANN} {fmt_num(ann, 2)} V·s; " + ", ".join(parts) + " V·s"
    ok = not worse
    return Claim(
        key="better_than_pi",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=REPRODUCED if ok else NOT_REPRODUCED,
        reason="; ".join(([] if ok else ["PI better: " + ", ".join(worse)]) + _left_out(foreign)),
        numbers={"measured": ann},
    )


def c_like_mpc(cx: Context) -> Claim:
    """Judged in closed loop (boostnet.imitation): the ANN's metrics within the margins of the
    expert's on every segment of the paper's scenarios, which the network was not selected on.
    Decision agreement is reported beside it as a diagnostic, never as the verdict."""
    claim, src, paper = "ANN performs like the MPC it imitates", "Sec. V", "similar"
    m = imitation.Margins.of(cx.margins or {})
    crit = "closed-loop metrics within the margins of the MPC's on every segment of the paper's scenarios"
    scs, foreign = _shipped(cx, [s for s in PAPER_SCENARIOS if cx.ev.has(ANN, s) and cx.ev.has("mpc", s)])
    if not scs:
        why = "; ".join(foreign) or f"{ANN} and mpc not both evaluated"
        return _missing("like_mpc", claim=claim, source=src, paper=paper, criterion=crit, why=why)
    met = cx.art.metrics[cx.art.metrics["scenario"].isin(scs)]
    cand = met[met["controller"] == ANN].assign(candidate=0)
    checks = imitation.compare(cand, met[met["controller"] == "mpc"], m)

    def weighted(metric):  # a per-segment diagnostic, averaged over the paper scenarios by duration
        num = den = 0.0
        for s in scs:
            sc = cx.ev.scenario[s]
            for g in cx.ev.segments(s):
                a = cx.ev.get(ANN, s, g, metric)
                w = sc.segment_end(g) - sc.segment_start(g)
                if np.isfinite(a) and np.isfinite(w):
                    num, den = num + a * w, den + w
        return num / den if den else float("nan")

    agree, gap = weighted("mpc_agreement"), weighted("cost_gap_rel")
    bad = checks[~checks["ok"]]
    fails = [
        f"{r.check} on {r.scenario} seg {int(r.segment)} ({fmt_num(r.value, 3)} vs {fmt_num(r.expert, 3)})"
        for r in bad.itertuples()
    ]
    worst = float(checks["use"].max()) if len(checks) else float("nan")
    ok = bool(len(checks)) and bad.empty
    meas = (
        f"{len(bad)} of {plural(len(checks), 'check')} outside the margins (worst margin use {fmt_num(worst, 2)}); "
        f"decision agreement {fmt_num(100 * agree, 2)} % (a diagnostic)"
        + (f"; the expert's cost gap {fmt_num(100 * gap, 3)} % of its own cost" if np.isfinite(gap) else "")
    )
    reason = "; ".join(
        ([("; ".join(fails[:3]) + (" …" if len(fails) > 3 else ""))] if fails else [])
        + _left_out(foreign)
        + [f"margins: {m.describe()}"]
    )
    return Claim(
        key="like_mpc",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=REPRODUCED if ok else NOT_REPRODUCED,
        reason=reason,
        numbers={
            "measured": worst,
            "agreement_pct": 100 * agree if np.isfinite(agree) else float("nan"),
            "cost_gap_pct": 100 * gap if np.isfinite(gap) else float("nan"),
        },
    )


def _fsw(cx: Context, c: str) -> tuple[list[tuple[float, str]], int]:
    """Steady-state switching frequencies of ``c`` where it regulates: loaded segments of nominal-plant
    scenarios with |steady-state error| within the settling band. Returns ([(f, 'scenario/seg')], n_skipped)."""
    vals, skipped = [], 0
    for s in cx.ev.scenarios:
        sc = cx.ev.scenario[s]
        if not sc.nominal or not cx.ev.has(c, s) or cx.ev.diverged(c, s) or cx.ev.foreign(s):
            continue
        for g in cx.ev.segments(s):
            r = sc.value_at("load_ohm", sc.segment_end(g) - 1e-9)
            v = cx.ev.get(c, s, g, "switching_freq_hz")
            e = cx.ev.get(c, s, g, "steady_state_error_v")
            if not (math.isfinite(r) and np.isfinite(v)):
                continue
            if not (np.isfinite(e) and abs(e) <= cx.band * abs(cx.ev.vref(s, g))):
                skipped += 1
                continue
            vals.append((float(v), f"{md_text(s)} seg {g}"))
    return vals, skipped


def c_fsw(cx: Context) -> Claim:
    claim, src, paper = "ANN switches at a constant frequency (unlike the MPC)", "Sec. V", "constant"
    tol = cx.tol["fsw_spread_rel"]
    crit = (
        f"(max − min) / max ≤ {fmt_num(100 * tol, 0)} % over the loaded segments of the nominal-plant scenarios "
        f"where it regulates (|steady-state error| ≤ {fmt_num(100 * cx.band, 0)} % of Vref)"
    )
    vals, skipped = _fsw(cx, ANN)
    foreign = _shipped(cx, [s for s in cx.ev.scenarios if cx.ev.has(ANN, s)])[1]
    if not vals:
        why = f"no regulating loaded segment of {ANN} recorded on a shipped scenario"
        return _missing(
            "fsw",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit,
            why="; ".join([why] + _left_out(foreign)),
        )
    lo, hi = min(vals), max(vals)
    spread = (hi[0] - lo[0]) / hi[0] if hi[0] > 0 else 0.0
    mv, _ = _fsw(cx, "mpc")
    mspread = float("nan")
    if mv:
        mspread = (max(mv)[0] - min(mv)[0]) / max(mv)[0] if max(mv)[0] > 0 else 0.0
    mpc = (
        f"; MPC {fmt_num(min(mv)[0] / 1e3, 2)}–{fmt_num(max(mv)[0] / 1e3, 2)} kHz (spread {fmt_num(100 * mspread)} %, "
        f"{plural(len(mv), 'segment')})"
        if mv
        else ""
    )
    meas = f"{fmt_num(lo[0] / 1e3, 2)}–{fmt_num(hi[0] / 1e3, 2)} kHz (spread {fmt_num(100 * spread)} %, {plural(len(vals), 'segment')}){mpc}"
    # two halves, a verdict on each: the ANN's frequency is constant; the MPC's is not ("unlike")
    first = spread <= tol and hi[0] > 0
    second = bool(mv) and mspread > tol
    halves = [
        f"first half (ANN constant): {'holds' if first else 'fails'}"
        + (
            ""
            if first
            else f", min at {lo[1]}, max at {hi[1]}: the network imitates a variable-frequency FCS-MPC"
        ),
        "second half (unlike the MPC): "
        + (
            "not measured (no MPC run)"
            if not mv
            else (
                "holds"
                if second
                else f"fails, the MPC's spread is {fmt_num(100 * mspread)} % ≤ {fmt_num(100 * tol, 0)} % too"
            )
        ),
    ]
    if first and second:
        verdict = REPRODUCED
    elif first and not mv:
        verdict = DIFFERS
    else:
        verdict = NOT_REPRODUCED
    if skipped:
        halves.append(f"{plural(skipped, 'segment')} left out where {ANN} does not regulate")
    reason = "; ".join(halves + _left_out(foreign))
    return Claim(
        key="fsw",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit + f"; and the MPC's spread > {fmt_num(100 * tol, 0)} % (unlike the MPC)",
        verdict=verdict,
        reason=reason,
        numbers={"measured": 100 * spread, "mpc": 100 * mspread},
    )


def _num_or_none(x):
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def bench_decision_cost(bench, horizon: int) -> dict | None:
    """MPC (horizon N) vs ANN cost from ``bench.json`` (section ``decision_cost`` of ``make bench``):
    analytic operations and compiled-C time per decision, plus the side-by-side time ratios MPC/ANN."""
    dc = bench.get("decision_cost") if isinstance(bench, dict) else None
    if not isinstance(dc, dict):
        return None
    n, h = str(horizon), dc.get("hidden")
    by_h = (dc.get("ann_by_hidden") or {}).get(str(h)) or {}
    out = {
        "hidden": h,
        "ops_mpc": _num_or_none((dc.get("mpc_flops") or {}).get(n)),
        "ops_ann": _num_or_none(dc.get("ann_flops")),
        "c_mpc_us": _num_or_none((dc.get("mpc_c_us") or {}).get(n)),
        "c_ann_us": _num_or_none(by_h.get("c", dc.get("ann_c_us"))),
        "ratios": {
            k: _num_or_none(v.get("median"))
            for k, v in (dc.get(f"mpc_over_ann_time_ratio_at_N{n}") or {}).items()
            if isinstance(v, dict)
        },
        "crossover_ops": dc.get("crossover_horizon_flops"),
        "crossover_time": dc.get("crossover_horizon_time_by_impl") or {},
        "by_hidden": dc.get("ann_by_hidden") or {},
    }
    return out if out["c_mpc_us"] is not None and out["c_ann_us"] is not None else None


def embedded_cost_text(bench) -> str:
    """The emulated Cortex-M4 figures of ``bench.json`` (section ``embedded`` of ``make bench``): the
    network against each expert in instructions per decision and as a share of the period ("" if none)."""
    ec = bench.get("embedded_cost") if isinstance(bench, dict) else None
    if not isinstance(ec, dict):
        return ""
    ann = (ec.get("networks") or {}).get("ann_f32_tansig")
    if not isinstance(ann, dict):
        return ""
    clock = fmt_num(float(ec.get("clock_hz", 168e6)) / 1e6, 0)

    def part(label, d):
        i = d["instructions"]
        return (
            f"{label} {fmt_num(i['median'], 0)} (worst {fmt_num(i['worst'], 0)}, "
            f"{fmt_num(100 * i['period_share_worst'], 1)} % of {fmt_num(ec.get('period_us', 50), 0)} µs)"
        )

    bits = [part("float32 ANN", ann)]
    for key, label in (("expert_n1", "N = 1 expert"), ("expert_long", "long expert")):
        ex = ec.get(key)
        if isinstance(ex, dict):
            side = "cheaper" if ec.get(f"ann_f32_cheaper_than_{key}_target") else "dearer"
            host = ec.get(f"ann_f64_cheaper_than_{key}_host")
            host_txt = "" if host is None else f", on the host {'cheaper' if host else 'dearer'}"
            bits.append(f"{part(label, ex)}: the ANN is {side} on the target{host_txt}")
    return (
        f"on an emulated Cortex-M4 (instructions per decision, at {clock} MHz assuming one cycle per "
        "instruction): " + "; ".join(bits)
    )


def time_side(ann: dict, mpc: dict) -> int:
    """The C times' comparison with its tolerance, the samples' interquartile range: -1 the ANN is
    cheaper (its upper quartile below the MPC's lower one), +1 dearer (its lower quartile above the
    MPC's upper one), 0 a tie within the spread. Quartiles, not min-max: one sample slowed by other
    work on the machine must not decide."""
    if float(ann["q3"]) < float(mpc["q1"]):
        return -1
    if float(ann["q1"]) > float(mpc["q3"]):
        return 1
    return 0


def cost_verdict(cheaper_ops: bool, side: int) -> str:
    """The computation claim's rule on the cost stage's numbers: cheaper in operations and in C time
    (beyond the spread) reproduces it, dearer in both contradicts it, anything else differs."""
    if cheaper_ops and side < 0:
        return REPRODUCED
    if not cheaper_ops and side > 0:
        return NOT_REPRODUCED
    return DIFFERS


def _ns(d: dict) -> str:
    return f"{fmt_num(d['median'], 1)} [{fmt_num(d['q1'], 1)}–{fmt_num(d['q3'], 1)}] ns"


C_INPUTS = ("vref_v", "vc_v", "il_a")  # the C network's inputs (boostnet.decision_cost.C_FEATURES)


def _w_tanh(dc: dict):
    return next((n["w_tanh"] for n in (dc.get("networks") or {}).values() if "w_tanh" in n), "?")


def _computation_stage(cx: Context) -> Claim:
    """The configured expert against the trained BR network, from the cost stage
    (cost/decision_cost.json, part of make all): operations (analytic) and C time (measured here)."""
    claim, src, paper = "ANN has less computational burden than MPC", "abstract, Sec. V", "less"
    dc = cx.art.cost
    horizon = int((dc.get("expert") or {}).get("horizon", cx.expert.get("horizon", 1)))
    t = dc.get("decision_time") or {}
    reps = t.get("repeats", "?")
    crit = (
        f"ANN cheaper than the N = {horizon} MPC in operations (tanh = {md_text(_w_tanh(dc))} ops) and in C time "
        f"beyond the spread (the upper quartile of its {md_text(reps)} samples below the MPC's lower one); dearer in "
        "both: not reproduced"
    )
    ex, net = dc.get("expert") or {}, (dc.get("networks") or {}).get("br")
    ns = t.get("ns_per_decision") or {}
    if not ex.get("measured") or net is None:
        why = ex.get("why") or "cost/decision_cost.json has no train/br network"
        return Claim(
            key="computation",
            claim=claim,
            source=src,
            paper=paper,
            measured="—",
            criterion=crit,
            verdict=NOT_MEASURED,
            reason=md_text(why),
        )
    h = md_text(net["hidden"])
    ops_txt = f"ops {fmt_num(ex['ops'], 0)} vs {fmt_num(net['ops'], 0)}"
    if "mpc" not in ns or "br" not in ns:
        why = t.get("error") or (
            f"the C network takes the inputs {', '.join(C_INPUTS)}; this one "
            f"{', '.join(map(md_text, net.get('features') or []))}"
        )
        meas = f"N = {horizon} MPC vs {h}-neuron ANN: {ops_txt}; no C time"
        return Claim(
            key="computation",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=NOT_MEASURED,
            reason=f"C time not measured: {md_text(why)}",
        )
    cheaper_ops = float(net["ops"]) < float(ex["ops"])
    side = time_side(ns["br"], ns["mpc"])
    m = t.get("machine") or {}
    where = (
        f"{md_text(m.get('cpu', '?'))}, {md_text(m.get('cores', '?'))} cores, load {md_text(m.get('load_before'))}; "
        f"{md_text(t.get('compiler', '?'))}"
    )
    meas = (
        f"N = {horizon} MPC vs {h}-neuron ANN: {ops_txt}; C {_ns(ns['mpc'])} vs {_ns(ns['br'])} per decision "
        f"(median [quartiles] of {md_text(reps)} samples)"
    )
    agree = dc.get("agreement") or {}
    bits = [
        "operations: "
        + ("the ANN is cheaper" if cheaper_ops else "the MPC is cheaper")
        + "; C time: "
        + {-1: "the ANN is cheaper", 1: "the MPC is cheaper", 0: "a tie within the spread"}[side]
    ]
    cross = net.get("crossover_horizon_ops")
    if cross is not None:
        bits.append(f"the ANN needs fewer operations than the MPC from N = {md_text(cross)}")
    w1 = (net.get("ops_by_tanh_weight") or {}).get("1")
    if w1 is not None:
        bits.append(f"with tanh = 1 op the ANN needs {fmt_num(w1, 0)}")
    if "mpc" in agree and "br" in agree:
        bits.append(
            f"the C code decides as the project's controllers at {fmt_num(100 * agree['mpc'], 1)} % (MPC) and "
            f"{fmt_num(100 * agree['br'], 1)} % (ANN) of the {md_text((dc.get('states') or {}).get('n', '?'))} "
            "test-split states"
        )
    bits.append(f"measured on {where}")
    emb = embedded_cost_text(cx.art.bench)
    if emb:
        bits.append(emb)
    return Claim(
        key="computation",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=cost_verdict(cheaper_ops, side),
        reason="; ".join(bits),
        numbers={
            "measured": float(ex["ops"]) / float(net["ops"]),
            "time_ratio": float(ns["mpc"]["median"]) / float(ns["br"]["median"]),
        },
    )


def cheaper_verdict(cheaper_ops: bool, cheaper_c: bool) -> str:
    """The computation claim's rule: cheaper in operations and in C time; in one of them: differs."""
    if cheaper_ops and cheaper_c:
        return REPRODUCED
    return NOT_REPRODUCED if not (cheaper_ops or cheaper_c) else DIFFERS


def _computation_bench(cx: Context) -> Claim:
    """The N-step enumeration MPC of this pipeline against the ANN, from bench.json (make bench)."""
    claim, src, paper = "ANN has less computational burden than MPC", "abstract, Sec. V", "less"
    horizon = int(cx.expert.get("horizon", 1))
    crit = f"ANN cheaper than the N = {horizon} MPC in operations and in compiled time (bench.json)"
    br = cx.art.train.get("br") or {}
    b = bench_decision_cost(cx.art.bench, horizon)
    if b is None:
        why = (
            "no cost/decision_cost.json (make cost; make all runs it)"
            if cx.art.bench is None
            else "no cost/decision_cost.json (make cost), and bench.json has no decision_cost section"
        )
        n_par, h = br.get("n_params"), br.get("hidden")
        ops = (
            (
                f"; per decision the {h}-neuron net needs ≈ {n_par} multiply-adds and {h} tanh, the N = {horizon} "
                f"MPC evaluates {plural(2**horizon, 'switch sequence')}"
            )
            if n_par
            else ""
        )
        emb = embedded_cost_text(cx.art.bench)
        return Claim(
            key="computation",
            claim=claim,
            source=src,
            paper=paper,
            measured="—",
            criterion=crit,
            verdict=NOT_MEASURED,
            reason=why + ops + (f"; {emb}" if emb else ""),
        )
    cheaper_ops = b["ops_ann"] is not None and b["ops_mpc"] is not None and b["ops_ann"] < b["ops_mpc"]
    cheaper_c = b["c_ann_us"] < b["c_mpc_us"]
    h = md_text(b["hidden"])
    meas = (
        f"N = {horizon} MPC vs {h}-neuron ANN: ops {fmt_num(b['ops_mpc'], 0)} vs {fmt_num(b['ops_ann'], 0)}, "
        f"C {fmt_num(1e3 * b['c_mpc_us'], 0)} vs {fmt_num(1e3 * b['c_ann_us'], 0)} ns"
    )
    if b["ratios"]:
        meas += "; time MPC/ANN " + ", ".join(
            f"{md_text(k)} ×{fmt_num(v, 2)}" for k, v in b["ratios"].items() if v is not None
        )
    verdict = cheaper_verdict(cheaper_ops, cheaper_c)
    bits = []
    if b["crossover_ops"] is not None:
        bits.append(f"the ANN is cheaper in operations from N = {md_text(b['crossover_ops'])}")
    c_cross = {k: v for k, v in b["crossover_time"].items() if "C" in k.split()}
    if c_cross:
        bits.append("in C time from N = " + ", ".join(md_text(v) for v in c_cross.values()))
    own = br.get("hidden")
    if own is not None and str(own) != str(h) and str(own) in b["by_hidden"]:
        bits.append(
            f"the trained {own}-neuron net: C {fmt_num(1e3 * b['by_hidden'][str(own)].get('c', float('nan')), 0)} ns"
        )
    if embedded_cost_text(cx.art.bench):
        bits.append(embedded_cost_text(cx.art.bench))
    return Claim(
        key="computation",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=verdict,
        reason="; ".join(bits),
        numbers={"measured": b["c_mpc_us"] / b["c_ann_us"]},
    )


def _stale_cost(cx: Context, dc: dict) -> str | None:
    """Why decision_cost.json does not measure this folder's networks (None if it does)."""
    read = getattr(cx.art.inputs, "read_hashes", {}) or {}
    for model, net in (dc.get("networks") or {}).items():
        have = read.get(f"train/{model}/weights.npz")
        if have is None or net.get("weights_sha256") != have:
            return f"decision_cost.json measured another train/{model} (re-run python -m bench.expert_cost)"
    return None


def _computation_long(cx: Context) -> list[Claim]:
    """The imitating network against both experts, from decision_cost.json (make long)."""
    claim, src, paper = "ANN has less computational burden than MPC", "abstract, Sec. V", "less"
    crit = "ANN cheaper than the expert in operations and in C time (decision_cost.json)"
    crit_n1 = crit.replace("the expert", "the N = 1 current-reference expert")
    claim_n1 = claim + " (against the N = 1 current-reference expert)"
    dc = cx.art.decision_cost
    why = (
        None if isinstance(dc, dict) else "no decision_cost.json (make long runs python -m bench.expert_cost)"
    )
    why = why or _stale_cost(cx, dc)
    nets = (dc or {}).get("networks") or {}
    if why is None and "br" not in nets:
        why = "decision_cost.json has no train/br network"
    if why is not None:
        return [
            Claim(
                key="computation",
                claim=claim,
                source=src,
                paper=paper,
                measured="—",
                criterion=crit,
                verdict=NOT_MEASURED,
                reason=why,
            ),
            Claim(
                key="computation_n1",
                claim=claim_n1,
                source=src,
                paper=paper,
                measured="—",
                criterion=crit_n1,
                verdict=NOT_MEASURED,
                reason=why,
            ),
        ]
    goal = float(cx.tol["computation_ratio_goal"])
    net, ex, n1 = nets["br"], dc["expert_long"], dc["expert_n1"]
    ann_ns, ann_ops, h = float(net["c_ns"]), float(net["ops"]), md_text(net["hidden"])

    def verdict(ops, ns):
        return cheaper_verdict(ann_ops < ops, ann_ns < ns)

    ratio = float(ex["c_bnb_ns"]) / ann_ns
    meas = (
        f"expert (span {fmt_num(ex['span_ms'], 2, 'ms')}, {md_text(ex['sequences'])} sequences): C branch and bound "
        f"{fmt_num(ex['c_bnb_ns'], 0)} ns ({fmt_num(ex['nodes_bnb'], 0)} nodes, ≈ {fmt_num(ex['ops_bnb'], 0)} ops), "
        f"full enumeration {fmt_num(ex['c_enumerate_ns'], 0)} ns, numpy batched {fmt_num(ex['numpy_batched_ns'], 0)} ns; "
        f"{h}-neuron ANN: C {fmt_num(ann_ns, 0)} ns, {fmt_num(ann_ops, 0)} ops"
    )
    reason = (
        f"the expert costs {fmt_num(ratio, 1)}× the network in C (goal ≥ {fmt_num(goal, 0)}×: "
        f"{'met' if ratio >= goal else 'not met'}); timings of one machine, median of repeats"
    )
    emb = embedded_cost_text(cx.art.bench)
    reason += f"; {emb}" if emb else ""
    ratio_n1 = float(n1["c_ns"]) / ann_ns
    meas_n1 = (
        f"N = 1 expert: C {fmt_num(n1['c_ns'], 1)} ns, {fmt_num(n1['ops'], 0)} ops; "
        f"{h}-neuron ANN: C {fmt_num(ann_ns, 0)} ns, {fmt_num(ann_ops, 0)} ops"
    )
    reason_n1 = (
        f"the N = 1 law is {fmt_num(1 / ratio_n1, 1)}× cheaper than the network: there is nothing to lighten"
        if ratio_n1 < 1
        else ""
    )
    return [
        Claim(
            key="computation",
            claim=claim,
            source=src,
            paper=paper,
            measured=meas,
            criterion=crit,
            verdict=verdict(ex["ops_bnb"], ex["c_bnb_ns"]),
            reason=reason,
            numbers={"measured": ratio},
        ),
        Claim(
            key="computation_n1",
            claim=claim_n1,
            source=src,
            paper=paper,
            measured=meas_n1,
            criterion=crit_n1,
            verdict=verdict(n1["ops"], n1["c_ns"]),
            reason=reason_n1,
            numbers={"measured": ratio_n1},
        ),
    ]


def c_computation(cx: Context) -> list[Claim]:
    """The long-horizon expert: decision_cost.json (make long); else the cost stage's measurement
    (make all), and without one bench.json's (make bench)."""
    if cx.expert.get("cost") == "voltage":
        return _computation_long(cx)
    if getattr(cx.art, "cost", None) is not None:
        return [_computation_stage(cx)]
    return [_computation_bench(cx)]


def _literal_row(cx: Context, run: dict, first: bool) -> Claim:
    n = int(run.get("horizon", 1))
    span = run.get("span_ms", 1e3 * n / float(cx.plant.get("fs_hz", 20000.0)))
    if first and n == 1:
        key, claim = "literal", "MPC with the cost of eq. (6), N = 1, boosts Vin to Vref"
    else:
        key, claim = (
            f"literal_N{n}",
            f"MPC with the cost of eq. (6), N = {n} ({fmt_num(span, 2, 'ms')} span), boosts Vin to Vref",
        )
    src, paper, crit = "Sec. II, eq. (6)", "regulates", "output ends above Vin + 1 V"
    ok = bool(run.get("boosted"))
    meas = (
        f"switch ON {fmt_num(100 * float(run['switch_on_share']))} % of periods, max {fmt_num(float(run['vc_max_v']), 2, 'V')}, "
        f"final {fmt_num(float(run['vc_final_v']), 2, 'V')} (Vref {fmt_num(float(run['vref_v']), 0, 'V')})"
    )
    reason = (
        ""
        if ok
        else (
            "turning the switch on lowers v(k+1) (non-minimum phase), so a voltage cost over "
            f"{fmt_num(span, 2, 'ms')} prefers OFF (the response needs ~1 ms to turn); the expert here uses the "
            f"'{md_text(cx.expert.get('cost', '?'))}' cost with N = {md_text(cx.expert.get('horizon', '?'))}"
        )
    )
    return Claim(
        key=key,
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=REPRODUCED if ok else NOT_REPRODUCED,
        reason=reason,
        numbers={"measured": float(run["vc_final_v"])},
    )


def _literal_long(cx: Context) -> Claim | None:
    """Eq. (6)'s voltage cost over the long expert's span (its blocking and weighting, no other term:
    ``paper_literal.json`` "long"): does it regulate paper_normal? Only for cost ``voltage``."""
    if cx.expert.get("cost") != "voltage":
        return None
    run = (cx.art.literal or {}).get("long")
    src, paper = "Sec. II, eq. (6)", "regulates"
    tol = float(cx.tol["long_sse_v"])
    crit = f"|steady-state error| <= {fmt_num(tol, 2, 'V')} on paper_normal's start-up segment"
    if not run:
        claim = "MPC with the cost of eq. (6) over the expert's long span regulates"
        return _missing(
            "literal_long",
            claim=claim,
            source=src,
            paper=paper,
            criterion=crit,
            why="evaluate/paper_literal.json has no long-span run",
        )
    span = float(run["span_ms"])
    claim = f"MPC with the cost of eq. (6) over a {fmt_num(span, 2, 'ms')} span (move blocking) regulates"
    sse = run.get("steady_state_error_v")
    sse = float("nan") if sse is None else float(sse)
    settle = run.get("settling_time_s")
    settle = float("nan") if settle is None else float(settle)
    ok = math.isfinite(sse) and abs(sse) <= tol
    meas = (
        f"steady-state error {fmt_num(sse, 3, 'V')}, settles in {fmt_num(1e3 * settle, 1, 'ms')}, "
        f"peak {fmt_num(run.get('peak_il_a'), 1, 'A')}"
    )
    why = (
        f"N = {md_text(run['horizon'])}, blocking {md_text(run['blocking'])}"
        f"{', length-weighted' if run.get('weight_by_length') else ''}: the span outlasts the non-minimum-phase dip"
    )
    return Claim(
        key="literal_long",
        claim=claim,
        source=src,
        paper=paper,
        measured=meas,
        criterion=crit,
        verdict=REPRODUCED if ok else NOT_REPRODUCED,
        reason=why,
        numbers={"measured": sse},
    )


def c_literal(cx: Context) -> list[Claim]:
    claim = "MPC with the cost of eq. (6), N = 1, boosts Vin to Vref"
    src, paper, crit = "Sec. II, eq. (6)", "regulates", "output ends above Vin + 1 V"
    lit = cx.art.literal
    if not lit:
        out = [
            _missing(
                "literal",
                claim=claim,
                source=src,
                paper=paper,
                criterion=crit,
                why="evaluate/paper_literal.json absent (evaluate.literal_check=false)",
            )
        ]
    else:
        runs = lit.get("by_horizon") or [lit]
        out = [_literal_row(cx, r, k == 0) for k, r in enumerate(runs)]
    long = _literal_long(cx)
    return out + ([long] if long is not None else [])


def evaluate_claims(cx: Context) -> list[Claim]:
    pis = [c for c in cx.ev.controllers if c.startswith("pi_")]
    out = [
        c_rows(cx),
        c_balance(cx),
        c_split(cx),
        c_hidden(cx),
        c_search_resolves(cx),
        c_accuracy(cx),
        *c_literal(cx),
        c_settle(cx),
        c_disconnect(cx),
        c_reconnect(cx),
        c_reconnect_transient(cx),
        c_double(cx),
        c_offset(cx),
    ]
    out += [c_pi_overshoot(cx, p) for p in pis] or [c_pi_overshoot(cx, "pi_paper")]
    out += [c_better_than_pi(cx, pis), c_like_mpc(cx), c_fsw(cx), *c_computation(cx)]
    return out


#: docs/paper-notes.md section 2 - where the printed equations must not be implemented as printed.
ERRATA = [
    (
        "Eqs. (1)–(2) use one symbol R for both the inductor's series resistance and the load; "
        "the model here keeps two: `rl_ohm` (series) and the scenario's load resistance."
    ),
    (
        "The switched model needs the diode: switch OFF with i_L = 0 and Vin < v is the discontinuous mode "
        "(di/dt = 0, C dv/dt = −v/R_load); the inductor current never goes negative."
    ),
    (
        "Eq. (4) has the wrong sign on the T·R/L term and drops the T·Vin/L input term; forward Euler of the "
        "model gives i(k+1) = (1 − T rL/L) i(k) + (u(k) − 1)(T/L) v(k) + (T/L) Vin."
    ),
    (
        "Eq. (6), J = (V*c(k+1)² − Vc(k+1))², is dimensionally inconsistent; the text calls it the squared "
        "distance between controlled and reference signals."
    ),
    '"J represents the number of hidden layers" means the number of hidden neurons.',
    (
        "Each piecewise-affine mode is discretised exactly here (zero-order hold via the matrix exponential); "
        "forward Euler is an approximation whose error must be measured."
    ),
    (
        'Table II prints C = 100 mF; the paper\'s "no transient" observations fit 100 mF, not 100 µF '
        "(both are plant presets: `plant=paper`, `plant=paper_100uF`)."
    ),
]
