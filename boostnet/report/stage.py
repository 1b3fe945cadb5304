"""report: the reproduction report from every stage's artifacts.

Writes ``<paths.reports_dir>/report.md``, ``report.html`` (self-contained), ``figures/*.png`` and
``metrics.json`` (flat key -> number, for DVC). Reads ``simulate/``, ``split/``, ``search/``,
``train/<model>/`` (models of ``train.models``), ``evaluate/`` and, when present, ``cost/`` (the
decision cost, part of ``make all``) and ``<reports_dir>/bench.json`` / ``bench.md``. Options: ``report.*`` (conf/config.yaml).
"""

from __future__ import annotations

from dataclasses import asdict

from boostnet.pipeline import settings
from boostnet.pipeline.lineage import Inputs, stage_config
from boostnet.pipeline.paths import ROOT, data_dir, reports_dir
from boostnet.text import plural

from .artifacts import load_artifacts
from .build import build_report, options
from .output import environment, write_report


def run(cfg):
    st = settings.load(cfg)
    rcfg = asdict(st.report)
    models = list(st.train.models)
    options(rcfg)  # bad report.* settings fail before anything is read
    # Every file through lineage: modified, stale, unvouched or made with other config is refused.
    inputs = Inputs(data_dir(cfg), "report", stage_config(cfg, "report"))
    art = load_artifacts(data_dir(cfg), reports_dir(cfg), models, inputs=inputs)
    made_with = art.simulate_meta.get("config") or {}  # the configuration that produced the data
    expert = made_with.get("expert") or asdict(st.expert)
    plant = made_with.get("plant") or asdict(st.plant)
    scale = (made_with.get("scale") or {}).get("name") or st.scale.name
    env = environment(ROOT, art.simulate_meta.get("seed", st.seed), scale)
    rep = build_report(art, rcfg, env, expert, plant)
    write_report(rep, reports_dir(cfg))
    counts = {}
    for c in rep.claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    size = len(rep.html.encode()) / 1e6
    print(
        f"report: {plural(len(rep.claims), 'claim')} ({', '.join(f'{n} {v}' for v, n in counts.items())}), "
        f"{plural(len(rep.figures), 'figure')}, report.html {size:.2f} MB -> {reports_dir(cfg)}"
    )
    return rep
