"""report: the reproduction report from every stage's artifacts.

Writes ``<paths.reports_dir>/report.md``, ``report.html`` (self-contained), ``figures/*.png`` and
``metrics.json`` (flat key -> number, for DVC). Reads ``simulate/``, ``split/``, ``search/``,
``train/<model>/`` (models of ``train.models``), ``evaluate/`` and, when present,
``<reports_dir>/bench.json`` / ``bench.md``. Options: ``report.*`` (see boostnet.report.DEFAULTS).
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig, OmegaConf

from boostnet.report import build_report, environment, load_artifacts, options, write_report

from ._common import ROOT, data_dir, one_line_errors, plant_model, reports_dir, to_dict, verified_inputs


def run(cfg: DictConfig):
    rcfg = to_dict(cfg.report) if OmegaConf.select(cfg, "report") is not None else {}
    models = rcfg.pop("models", None) or list(OmegaConf.select(cfg, "train.models", default=["br", "mlp"]))
    options(rcfg)  # bad report.* settings fail before anything is read
    # Refuse modified or stale artifacts (each producer's meta.json vouches for its files).
    verified_inputs(cfg, "simulate", ["simulate/samples.parquet"])
    verified_inputs(cfg, "split", [f"split/{p}.parquet" for p in ("train", "val", "test")])
    verified_inputs(cfg, "search", ["search/selected.json"])
    verified_inputs(cfg, "train", [f"train/{m}/{f}" for m in models for f in ("weights.npz", "model.json")])
    verified_inputs(cfg, "evaluate", ["evaluate/traces.parquet", "evaluate/metrics.parquet"])
    art = load_artifacts(data_dir(cfg), reports_dir(cfg), models)
    made_with = art.simulate_meta.get("config") or {}  # the configuration that produced the data
    expert = made_with.get("expert") or to_dict(cfg.expert)
    plant = made_with.get("plant") or plant_model(cfg)
    scale = (made_with.get("scale") or {}).get("name") or OmegaConf.select(cfg, "scale.name", default="unknown")
    env = environment(ROOT, art.simulate_meta.get("seed", cfg.seed), scale)
    rep = build_report(art, rcfg, env, expert, plant)
    write_report(rep, reports_dir(cfg))
    counts = {}
    for c in rep.claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    size = len(rep.html.encode()) / 1e6
    print(f"report: {len(rep.claims)} claims ({', '.join(f'{n} {v}' for v, n in counts.items())}), "
          f"{len(rep.figures)} figures, report.html {size:.2f} MB -> {reports_dir(cfg)}")
    return rep


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
@one_line_errors
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
