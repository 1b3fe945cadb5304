"""Sweeps: prepare a Hydra job's inputs, gather a sweep folder's metrics, write plot data.

The library half of ``python -m stages.collect`` and ``stages.plots`` (no Hydra here: plain paths,
dicts and data frames). Seeding a job's inputs is boostnet.pipeline.seeding.

A *sweep folder* is what ``python -m stages.<stage> -m paths=sweep ...`` leaves under
``hydra.sweep.dir``: one folder per job, holding ``.hydra/overrides.yaml`` (the job's overrides)
and the job's own ``data/`` and ``reports/`` (``paths=sweep``). :func:`collect` reads every job's
metrics into one long table, one column per override key:

    job, <override keys...>, stage, controller, scenario, segment, metric, value

``stage`` is the stage whose artifact holds the number: ``simulate`` (``simulate/meta.json``
``rows`` and ``switch_on_share``), ``evaluate`` (``evaluate/metrics.parquet``,
every row), ``train`` (``train/<model>/metrics.json`` scalars, controller ``ann_<model>``),
``search`` (``search/selected.json`` ``hidden``) and ``report`` (``<reports>/metrics.json``).
``segment`` is null where a number is not per segment. Stages that a job copied from elsewhere
(``paths.seed_from``, listed in ``data/.seeded.json``) are not that job's results and are skipped.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import yaml

from boostnet import artifact_io
from boostnet.errors import ConfigError
from boostnet.pipeline.registry import CONTROLLERS
from boostnet.pipeline.seeding import SEEDED_FILE
from boostnet.scenario import PAPER_SCENARIOS
from boostnet.text import plural

# Headline numbers of the summary: (metric, how segments of one scenario combine, label).
# Scenarios then combine by their mean (``diverged``: max, i.e. "in any scenario").
HEADLINE = (
    ("iae_vs", "sum", "IAE (V s), summed over the segments"),
    ("overshoot_pct", "max", "overshoot (%), worst segment"),
    ("settling_time_s", "max", "settling time (s), worst segment (blank: did not settle)"),
    ("mpc_agreement", "mean", "agreement with the MPC (%), mean over the segments"),
    ("diverged", "max", "diverged (1 = in at least one scenario)"),
)
#: Headline metrics shown in % (the report's unit for them); stored as fractions.
PERCENT = ("mpc_agreement", "test_accuracy")
#: Panel titles of sweep.png: the metric with its unit.
PANEL = {
    "iae_vs": "IAE (V·s)",
    "overshoot_pct": "overshoot (%)",
    "settling_time_s": "settling time (s)",
    "mpc_agreement": "agreement with the MPC (%)",
    "test_accuracy": "test accuracy (%)",
}
TRAIN_SCALARS = ("test_accuracy", "val_accuracy", "train_accuracy", "gamma", "n_params", "epochs", "hidden")
TABLE_COLUMNS = ("job", "stage", "controller", "scenario", "segment", "metric", "value")


# --- Gathering a sweep ----------------------------------------------------------------------
def find_jobs(sweep_dir: Path) -> list[Path]:
    """Every job folder under ``sweep_dir`` (a folder holding ``.hydra/overrides.yaml``)."""
    return sorted(
        {p.parent.parent for p in Path(sweep_dir).rglob("overrides.yaml") if p.parent.name == ".hydra"}
    )


def _value(text: str):
    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return v if isinstance(v, (int, float, str, bool)) and v is not None else text


def parse_overrides(lines: list[str]) -> dict:
    """``["plant.c_f=0.1", "+sweep=mismatch", "~x"]`` -> ``{"plant.c_f": 0.1, "sweep": "mismatch"}``."""
    out = {}
    for line in lines:
        line = str(line)
        if "=" not in line:  # a deletion (~key) carries no value
            continue
        key, _, val = line.partition("=")
        out[key.lstrip("+~")] = _value(val)
    return out


def _job_dir(job: Path, kind: str) -> Path:
    """A job's data (``kind`` = data_dir) or reports folder: ``paths=sweep`` puts them in the job."""
    default = job / ("data" if kind == "data_dir" else "reports")
    if default.is_dir():
        return default
    cfg_file = job / ".hydra" / "config.yaml"
    if cfg_file.is_file():
        p = ((yaml.safe_load(cfg_file.read_text()) or {}).get("paths") or {}).get(kind)
        if isinstance(p, str) and "${" not in p and Path(p).is_absolute():
            return Path(p)
    return default


def _job_overrides(job: Path, sweep_dir: Path) -> list[str]:
    """The job's overrides as Hydra wrote them (a YAML list of strings); anything else is one line."""
    path = job / ".hydra" / "overrides.yaml"
    try:
        raw = yaml.safe_load(path.read_bytes().decode("utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError, OSError, RecursionError):
        raw = False
    raw = [] if raw is None else raw
    if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
        raise ConfigError(
            "sweep_dir",
            str(sweep_dir),
            f"job records as Hydra writes them ({path} is not a YAML list of overrides: re-run that job)",
        )
    return raw


def _job_config(job: Path) -> dict | None:
    """The job's config sections (``.hydra/config.yaml``, ``paths`` and interpolations left out):
    what lineage compares each stage's recorded config with, so a folder made with other settings
    is not filed under this job's overrides."""
    from omegaconf import OmegaConf

    path = job / ".hydra" / "config.yaml"
    if not path.is_file():
        return None
    try:
        c = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    except Exception:  # noqa: BLE001 - an unreadable record: one line, not a traceback
        raise ConfigError(
            "sweep_dir", str(job), f"job records as Hydra writes them ({path} is not a readable config)"
        ) from None
    if not isinstance(c, dict):
        return None
    return {k: v for k, v in c.items() if k != "paths" and "${" not in json.dumps(v, default=str)}


def _job_rows(job: Path) -> list[dict]:
    """A job's metrics, read through lineage (a stage that did not run in the job is skipped); each
    stage's recorded config must match the job's own, else the job is refused, not mislabelled."""
    from boostnet.pipeline.lineage import Inputs

    data, reports = _job_dir(job, "data_dir"), _job_dir(job, "reports_dir")
    seeded_file = data / SEEDED_FILE
    seeded = (
        set(artifact_io.read_json(seeded_file, "seeding").get("stages", []))
        if seeded_file.is_file()
        else set()
    )
    src = Inputs(data, "collect", _job_config(job))

    def ran(stage):
        return stage not in seeded and (data / stage).exists()

    rows = []
    if ran("simulate"):
        meta = src.meta("simulate")
        n, on = meta.get("rows"), (meta.get("rows_per_class") or {}).get("1")
        if isinstance(n, int) and isinstance(on, int) and n > 0:
            scenario = str((meta.get("scenario") or {}).get("name", ""))
            rows += [
                {
                    "stage": "simulate",
                    "controller": "mpc",
                    "scenario": scenario,
                    "segment": None,
                    "metric": k,
                    "value": float(v),
                }
                for k, v in (("rows", n), ("switch_on_share", on / n))
            ]
    if ran("evaluate"):
        df = src.parquet("evaluate/metrics.parquet", "evaluate")
        rows += [
            {
                "stage": "evaluate",
                "controller": str(r.controller),
                "scenario": str(r.scenario),
                "segment": int(r.segment),
                "metric": str(r.metric),
                "value": float(r.value),
            }
            for r in df.itertuples(index=False)
        ]
    if ran("train"):
        for rel in sorted(r for r in src.meta("train")["outputs"] if r.endswith("/metrics.json")):
            met = src.json(rel, "train")
            rows += [
                {
                    "stage": "train",
                    "controller": f"ann_{rel.split('/')[1]}",
                    "scenario": "",
                    "segment": None,
                    "metric": k,
                    "value": float(met[k]),
                }
                for k in TRAIN_SCALARS
                if isinstance(met.get(k), (int, float)) and not isinstance(met[k], bool)
            ]
    if ran("search"):
        h = src.json("search/selected.json", "search").get("hidden")
        if isinstance(h, int):
            rows.append(
                {
                    "stage": "search",
                    "controller": "",
                    "scenario": "",
                    "segment": None,
                    "metric": "hidden",
                    "value": float(h),
                }
            )
    rep = reports / "metrics.json"
    if rep.is_file():
        for k, v in sorted(artifact_io.read_json(rep, "report").items()):
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                rows.append(
                    {
                        "stage": "report",
                        "controller": "",
                        "scenario": "",
                        "segment": None,
                        "metric": k,
                        "value": float(v),
                    }
                )
    return rows


def collect(sweep_dir: Path):
    """The long table of every job's metrics under ``sweep_dir`` and what was swept.

    Returns ``(table, info)``; ``info`` has ``jobs`` (relative names), ``overrides`` (column
    names, in order), ``swept`` (overrides with more than one value, with their sorted values),
    ``fixed`` (overrides with one value) and ``empty`` (jobs without any metric: failed or not run).
    """
    import pandas as pd

    sweep_dir = Path(sweep_dir)
    jobs = find_jobs(sweep_dir)
    if not jobs:
        raise ConfigError(
            "sweep_dir", str(sweep_dir), "a Hydra sweep folder (job folders with .hydra/overrides.yaml)"
        )
    frames, over, empty = [], {}, []
    for job in jobs:
        name = job.relative_to(sweep_dir).as_posix() if job != sweep_dir else "."
        ov = parse_overrides(_job_overrides(job, sweep_dir))
        ov = {k: v for k, v in ov.items() if not k.startswith("paths")}
        over[name] = ov
        rows = _job_rows(job)
        if not rows:
            empty.append(name)
            continue
        frames.append(pd.DataFrame(rows).assign(job=name))
    keys = sorted({k for ov in over.values() for k in ov})
    table = (
        pd.concat(frames, ignore_index=True)
        if frames
        else pd.DataFrame(
            {c: pd.Series(dtype="float64" if c == "value" else "object") for c in TABLE_COLUMNS}
        )
    )
    for k in keys:
        vals = [over[j].get(k) for j in table["job"]]
        col = pd.Series(vals, dtype="object")
        if (
            all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals if v is not None)
            and vals
        ):
            col = pd.to_numeric(col)
        else:
            col = col.map(lambda v: None if v is None else str(v))
        table[k] = col.values
    table["segment"] = pd.array(table["segment"], dtype="Int64")
    table = table[["job", *keys, *TABLE_COLUMNS[1:]]]
    distinct = {
        k: sorted(
            {over[j].get(k) for j in over}, key=lambda v: (v is None, str(type(v)), v if v is not None else 0)
        )
        for k in keys
    }
    info = {
        "sweep_dir": str(sweep_dir),
        "jobs": sorted(over),
        "overrides": keys,
        "swept": {k: v for k, v in distinct.items() if len(v) > 1},
        "fixed": {k: v[0] for k, v in distinct.items() if len(v) == 1},
        "empty": empty,
    }
    return table, info


def headline(table, info):
    """Per job and controller: the HEADLINE numbers (evaluate) and test accuracy (train), wide.

    One row per (swept values..., controller); columns = metric names present. The metrics of
    :data:`PERCENT` are in % here (fractions in sweep.parquet).
    """
    import numpy as np
    import pandas as pd

    swept = list(info["swept"])
    ev = table[table["stage"] == "evaluate"]
    parts = []
    for metric, how, _ in HEADLINE:
        m = ev[ev["metric"] == metric]
        if m.empty:
            continue
        per_scenario = m.groupby(["job", "controller", "scenario"])["value"].agg(
            lambda s, how=how: (
                s.sum(min_count=1) if how == "sum" else (s.max(skipna=False) if how == "max" else s.mean())
            )
        )
        agg = per_scenario.groupby(["job", "controller"]).agg("max" if metric == "diverged" else "mean")
        parts.append(agg.rename(metric))
    tr = table[(table["stage"] == "train") & (table["metric"] == "test_accuracy")]
    if not tr.empty:
        parts.append(tr.set_index(["job", "controller"])["value"].rename("test_accuracy"))
    se = table[(table["stage"] == "search") & (table["metric"] == "hidden")]
    if not se.empty:
        parts.append(se.assign(controller="ann").set_index(["job", "controller"])["value"].rename("hidden"))
    if not parts:
        return pd.DataFrame(columns=["job", *swept, "controller"])
    wide = pd.concat(parts, axis=1).reset_index()
    keys = table.drop_duplicates("job").set_index("job")[swept] if swept else None
    if keys is not None:
        wide = wide.join(keys, on="job")
    wide = wide.replace([np.inf, -np.inf], np.nan)
    for m in PERCENT:
        if m in wide.columns:
            wide[m] = 100.0 * wide[m]
    return wide[
        ["job", *swept, "controller", *[c for c in wide.columns if c not in ("job", "controller", *swept)]]
    ]


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def summary_markdown(table, info, plot_name: str | None = "sweep.png") -> str:
    """A report section: what was swept, the headline numbers per point and controller, the plot."""
    wide = headline(table, info)
    swept = list(info["swept"])
    name = Path(info["sweep_dir"]).name
    from .render import md_code, md_text  # every name and value from the sweep's config is data

    def cell(v):
        return md_text(_fmt(v))

    lines = [f"## Sweep {md_code(name)}", ""]
    what = (
        ", ".join(f"{md_code(k)} ({', '.join(cell(v) for v in vals)})" for k, vals in info["swept"].items())
        or "nothing"
    )
    lines.append(f"{plural(len(info['jobs']), 'job')} in {md_code(info['sweep_dir'])}; swept: {what}.")
    if info["fixed"]:
        lines.append(
            "Same in every job: "
            + ", ".join(md_code(f"{k}={_fmt(v)}") for k, v in info["fixed"].items())
            + "."
        )
    if info["empty"]:
        lines.append(f"**No metrics (failed or not run): {', '.join(md_code(j) for j in info['empty'])}.**")
    scen = sorted(set(table.loc[table["stage"] == "evaluate", "scenario"]))
    lines += [
        "",
        f"Every number: `collect/sweep.parquet` ({len(table)} rows; columns "
        f"{', '.join(md_code(c) for c in table.columns)}). Scenarios combine by their mean"
        + (f" ({', '.join(md_text(x) for x in scen)})." if scen else "."),
    ]
    if plot_name:
        lines += ["", f"![{name}]({plot_name})"]
    labels = {m: label for m, _, label in HEADLINE}
    labels["test_accuracy"] = "test accuracy of the trained network (%)"
    labels["hidden"] = "hidden size selected by the search"
    for metric in [c for c in wide.columns if c not in ("job", "controller", *swept)]:
        sub = wide[["job", *swept, "controller", metric]]
        if sub[metric].isna().all():
            continue
        piv = sub.pivot_table(
            index=swept or ["job"], columns="controller", values=metric, aggfunc="first", dropna=False
        )
        lines += ["", f"### {md_text(labels.get(metric, metric))}", ""]
        head = [*(swept or ["job"]), *piv.columns]
        lines.append("| " + " | ".join(md_code(h) if h in swept else md_text(h) for h in head) + " |")
        lines.append("|" + " --- |" * len(head))
        for idx, row in piv.iterrows():
            idx = idx if isinstance(idx, tuple) else (idx,)
            lines.append("| " + " | ".join([*(cell(i) for i in idx), *(cell(v) for v in row.values)]) + " |")
    return "\n".join(lines) + "\n"


def plot_sweep(table, info, path: Path, dpi: int = 100) -> Path:
    """``sweep.png``: the headline numbers against the swept values.

    Two numeric swept keys: one heat map per controller and metric (IAE, overshoot). Otherwise one
    panel per metric against the first swept key, a line per controller (and per value of the
    other swept keys).
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    wide = headline(table, info)
    swept = list(info["swept"])
    metrics = [
        m
        for m in ("iae_vs", "overshoot_pct", "settling_time_s", "mpc_agreement", "test_accuracy")
        if m in wide.columns and not wide[m].isna().all()
    ]
    controllers = sorted(wide["controller"].unique()) if len(wide) else []
    numeric = all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for k in swept for v in info["swept"][k]
    )
    if len(swept) == 2 and numeric and metrics and controllers:
        kx, ky = swept
        xs, ys = info["swept"][kx], info["swept"][ky]
        shown = [m for m in metrics if m in ("iae_vs", "overshoot_pct")] or metrics[:1]
        fig = Figure(figsize=(2.6 * len(controllers) + 1, 2.5 * len(shown)), constrained_layout=True)
        axes = fig.subplots(len(shown), len(controllers), squeeze=False)
        for i, m in enumerate(shown):
            vals = wide[m].to_numpy(dtype=float)
            vmin, vmax = (np.nanmin(vals), np.nanmax(vals)) if np.isfinite(vals).any() else (0.0, 1.0)
            for j, c in enumerate(controllers):
                ax = axes[i][j]
                grid = np.full((len(ys), len(xs)), np.nan)
                for d in wide[wide["controller"] == c].to_dict("records"):
                    grid[ys.index(d[ky]), xs.index(d[kx])] = d[m]
                im = ax.imshow(grid, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
                for (yy, xx), v in np.ndenumerate(grid):
                    ax.text(
                        xx,
                        yy,
                        _fmt(float(v)) or "n/a",
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="white" if not np.isfinite(v) or v < (vmin + vmax) / 2 else "black",
                    )
                ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs])
                ax.set_yticks(range(len(ys)), [_fmt(y) for y in ys])
                ax.set_title(f"{c}: {PANEL.get(m, m)}", fontsize=8)
                if i == len(shown) - 1:
                    ax.set_xlabel(kx, fontsize=8)
                if j == 0:
                    ax.set_ylabel(ky, fontsize=8)
            fig.colorbar(im, ax=list(axes[i]), shrink=0.8)
    else:
        n = max(len(metrics), 1)
        fig = Figure(figsize=(4 * n, 3.2), constrained_layout=True)
        axes = fig.subplots(1, n, squeeze=False)
        kx = swept[0] if swept else "job"
        others = swept[1:]
        for ax, m in zip(axes[0], metrics):
            for c in controllers:
                sub = wide[(wide["controller"] == c) & wide[m].notna()]
                groups = sub.groupby(others, dropna=False) if others else [((), sub)]
                for key, g in groups:
                    g = g.sort_values(kx)
                    x = g[kx].to_numpy()
                    if not numeric or not swept:
                        x = [str(v) for v in x]
                    key = key if isinstance(key, tuple) else (key,)
                    label = c + "".join(f", {o}={_fmt(v)}" for o, v in zip(others, key))
                    ax.plot(x, g[m].to_numpy(dtype=float), marker="o", label=label)
            ax.set_xlabel(kx)
            ax.set_title(PANEL.get(m, m), fontsize=9)
            ax.grid(alpha=0.3)
        if metrics and controllers:
            axes[0][0].legend(fontsize=7)
    fig.suptitle(f"sweep {Path(info['sweep_dir']).name}", fontsize=10)
    import io

    buf = io.BytesIO()
    FigureCanvasAgg(fig)  # its own canvas: no pyplot, no backend switch
    fig.savefig(buf, format="png", dpi=dpi)
    return artifact_io.write_bytes(buf.getvalue(), Path(path))  # atomic; never onto a device or FIFO


# --- DVC plot data ----------------------------------------------------------------------------
TRACE_SCENARIOS = PAPER_SCENARIOS
TRACE_CONTROLLERS = tuple(CONTROLLERS)


def plot_data(data_dir: Path, out_dir: Path, max_rows: int = 2000, inputs=None) -> list[Path]:
    """CSV files for ``dvc plots`` (DVC reads CSV/JSON, not Parquet) from a pipeline's artifacts.

    ``search.csv`` (hidden, ``<model>_val_accuracy``/``_train_accuracy``, means over the seeds),
    ``br_history.csv`` (trainbr per epoch), ``evaluate.csv`` (controller, scenario, IAE summed over
    the segments, worst overshoot and settling time) and ``traces_<scenario>.csv`` for the paper's
    scenarios (t_s and one ``vc_v`` column per controller, every k-th sample, at most ``max_rows``
    rows; columns of controllers that were not run are empty). Stages that have not run are
    skipped; what is there is read through lineage (``inputs``, default a reader of ``data_dir``).
    """
    import pandas as pd

    from boostnet.pipeline.lineage import Inputs

    data_dir, out_dir = Path(data_dir), Path(out_dir)
    src = inputs if inputs is not None else Inputs(data_dir)

    def ran(rel):
        stage = rel.split("/", 1)[0]
        return (data_dir / stage).exists() and src.has(rel, stage)

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []

    def write(df, name):
        p = out_dir / name
        artifact_io.check_target(p)
        tmp = p.with_name(f".{p.name}.tmp")
        df.to_csv(tmp, index=False, float_format="%.9g")
        os.replace(tmp, p)
        written.append(p)

    if ran("search/results.parquet"):
        r = src.parquet("search/results.parquet", "search")
        g = r.groupby(["hidden", "model"])[["val_accuracy", "train_accuracy"]].mean().unstack("model")
        g.columns = [f"{model}_{col}" for col, model in g.columns]
        write(g.reset_index(), "search.csv")
    if ran("train/br/history.parquet"):
        write(src.parquet("train/br/history.parquet", "train"), "br_history.csv")
    if ran("evaluate/metrics.parquet"):
        m = src.parquet("evaluate/metrics.parquet", "evaluate")
        keep = {"iae_vs": "sum", "overshoot_pct": "max", "settling_time_s": "max"}
        cols = []
        for metric, how in keep.items():
            g = m[m["metric"] == metric].groupby(["controller", "scenario"])["value"]
            cols.append(
                (g.sum(min_count=1) if how == "sum" else g.agg(lambda v: v.max(skipna=False))).rename(metric)
            )
        e = pd.concat(cols, axis=1).reset_index()
        e.insert(0, "label", e["controller"] + " / " + e["scenario"])
        write(e, "evaluate.csv")
    if ran("evaluate/traces.parquet"):
        t = src.parquet("evaluate/traces.parquet", "evaluate")[["controller", "scenario", "t_s", "vc_v"]]
        for sc in TRACE_SCENARIOS:
            s = t[t["scenario"] == sc]
            if s.empty:
                continue
            w = s.pivot_table(index="t_s", columns="controller", values="vc_v", aggfunc="first")
            w = w.reindex(
                columns=[c for c in TRACE_CONTROLLERS] + [c for c in w.columns if c not in TRACE_CONTROLLERS]
            )
            step = max(1, math.ceil(len(w) / max_rows))
            write(w.iloc[::step].reset_index(), f"traces_{sc}.csv")
    return written
