"""dagger: DAgger against behaviour cloning at equal labels, the feature ablation, held-out scenarios.

Needs data made with ``dataset=general`` (e.g. ``make general``). Reads ``split/{train,val,test}.parquet``,
``search/selected.json`` (when ``dagger.hidden`` is null), optionally ``train/br/`` (the pipeline's own
behaviour-cloned net, compared on the held-out scenarios) and ``dagger.baseline_network`` (the
95 V-only net of the default pipeline, project-relative, e.g. ``data/train/br``).

Writes under ``dagger/``:
``rounds.parquet`` (replicate, round, method in {dagger, bc}, labels, val/test accuracy, mpc_agreement,
closed-loop error metrics on fixed validation episodes), ``ablation.parquet`` (feature sets),
``heldout_metrics.parquet`` (controller, scenario, segment, metric, value: like evaluate/metrics),
``heldout_traces.parquet`` (every 10th sample), ``eval_segments.parquet``, ``labels.parquet`` (the
labels each method added), ``<method>/`` (final network of replicate 0: weights.npz, model.json,
metrics.json; ``<method>/round_<r>/`` every round), ``meta.json`` (deterministic) and ``timing.json``.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import pandas as pd

import boostnet
from boostnet import artifact_io, network
from boostnet.controllers import make_expert
from boostnet.errors import ConfigError, MissingArtifactError, within
from boostnet.learning import dagger as imitation
from boostnet.learning import search as grid
from boostnet.scenario import load_scenario

from . import settings
from .config import experiment_config
from .lineage import Inputs, StageRun
from .paths import ROOT, SCENARIO_DIR, project_path
from .train import selected_hidden

SPLIT_FILES = ["split/train.parquet", "split/val.parquet", "split/test.parquet"]
# The settings the DAgger runs and the ablation both take.
SHARED_SETTINGS = "spec br_params eval_episodes eval_overrides restarts n_jobs band steady_window_s".split()


def dagger_settings(st: settings.Settings) -> dict:
    """What the stage needs from the settings (checked by the schema), in one dict."""
    if st.dataset["name"] != "general":
        raise ConfigError(
            "dataset.name",
            st.dataset["name"],
            "general: the dagger stage needs the generalising "
            "dataset (make general, or dataset=general with its own paths.data_dir)",
        )
    c = {
        "seed": st.seed,
        "features": list(st.features),
        **asdict(st.dagger),
        "band": float(st.evaluate.band),
        "steady_window_s": float(st.evaluate.steady_window_s),
    }
    c["ablation_skipped"] = {}  # every ablation feature is a closed-loop feature (the schema checks it)
    with within("models"):
        c["br_params"] = grid.model_params(asdict(st.models), "br", c["epochs"])
    c["spec"] = dict(st.dataset)
    with within("dagger.eval_overrides"):  # the validation episodes' spec, checked before any work
        imitation.eval_episode_spec(c["spec"], c["eval_episodes"], c["eval_overrides"])
    return c


def _hidden(stage, c) -> tuple[int, str]:
    if c["hidden"] is not None:
        return c["hidden"], "dagger.hidden"
    return selected_hidden(stage)


def _check_made_with_general(stage) -> None:
    """The simulate stage's data must come from the general dataset (its config is compared by
    lineage: dataset and expert are sections both stages read)."""
    made = stage.meta("simulate").get("config") or {}
    if (made.get("dataset") or {}).get("name") != "general":
        raise MissingArtifactError(
            stage.root / "simulate" / "meta.json", "simulate", "not made with dataset=general"
        )


def _load_base(stage, features_all: list[str]) -> dict:
    out = {}
    for part, rel in zip(("train", "val", "test"), SPLIT_FILES):
        df = stage.parquet(rel, "split", artifact_io.SAMPLE_COLUMNS)
        missing = [f for f in features_all if f not in df.columns]
        if missing:
            raise ConfigError("features", missing[0], f"columns of {Path(rel).name}: {list(df.columns)}")
        out[part] = df
    return out


def _baseline(c) -> tuple[dict | None, dict]:
    """The 95 V-only network (and the expert it imitated) if ``dagger.baseline_network`` exists."""
    if c["baseline_network"] is None:
        return None, {"skipped": "dagger.baseline_network is null"}
    d = project_path(c["baseline_network"])
    if not (d / network.WEIGHTS_FILE).is_file():
        return None, {
            "skipped": f"{c['baseline_network']} has no network (run the default pipeline: make train)"
        }
    if d.parent.name != "train":
        raise ConfigError(
            "dagger.baseline_network", c["baseline_network"], "a <data folder>/train/<model> folder"
        )
    # Another pipeline's network: read through that data folder's lineage (its config is its own).
    other = Inputs(d.parent.parent)
    folder = f"train/{d.name}"
    arrays, meta = other.network(folder, "train")
    info = {
        "path": str(c["baseline_network"]),
        "weights_sha256": other.read_hashes[f"{folder}/{network.WEIGHTS_FILE}"],
        "features": meta["features"],
        "hidden": meta["hidden"],
    }
    made = meta.get("config") or {}
    ex = made.get("expert") or {}
    info["expert"] = {"name": ex.get("name"), "cost": ex.get("cost")}
    if other.has(f"{folder}/metrics.json", "train"):
        info["test_accuracy"] = other.json(f"{folder}/metrics.json", "train").get("test_accuracy")
    return {"arrays": arrays, "features": list(meta["features"]), "expert": made.get("expert")}, info


def run(cfg) -> dict:  # noqa: C901 (tools/complexity.txt)
    st = settings.load(cfg)
    c = dagger_settings(st)
    plant = asdict(st.plant)
    expert_cfg = asdict(st.expert)
    mpc = make_expert(expert_cfg)
    heldout = [load_scenario(s, SCENARIO_DIR, ROOT, default_vin_v=plant["vin_v"]) for s in c["heldout"]]
    if len({s.name for s in heldout}) != len(heldout):
        raise ConfigError("dagger.heldout", c["heldout"], "scenarios with distinct names")
    stage = StageRun(cfg, "dagger")
    _check_made_with_general(stage)
    feats_all = sorted({f for fs in [c["features"], *c["ablation"]] for f in fs})
    base = _load_base(stage, feats_all)
    hidden, hidden_source = _hidden(stage, c)
    baseline, baseline_info = _baseline(c)
    train_br = None
    if (stage.root / "train").exists() and stage.has(f"train/br/{network.WEIGHTS_FILE}", "train"):
        arrays, meta = stage.network("train/br", "train")  # optional input: where train ran
        train_br = (arrays, list(meta["features"]))
    log = print if c["progress"] else (lambda *a, **k: None)

    # What the DAgger runs and the ablation share: the expert, the plant, the generator, the fits.
    shared = {key: c[key] for key in SHARED_SETTINGS}
    shared.update(mpc=mpc, model=plant, hidden=hidden)
    t0 = time.perf_counter()
    results = []
    for j in range(c["replicates"]):
        log(f"dagger: replicate {j + 1}/{c['replicates']} (seed {c['seed'] + j})")
        results.append(
            imitation.run_dagger(
                base,
                features=c["features"],
                seed=c["seed"] + j,
                rounds=c["rounds"],
                episodes=c["episodes"],
                log=log,
                eval_seed=c["seed"],
                **shared,
            )
        )
    t_dagger = time.perf_counter() - t0

    t0 = time.perf_counter()
    no_ablation = (pd.DataFrame(), {})
    abl, _ = (
        imitation.ablation(base, c["ablation"], seed=c["seed"], **shared) if c["ablation"] else no_ablation
    )
    t_ablation = time.perf_counter() - t0

    r0 = results[0]
    last = c["rounds"]
    controllers = {
        "mpc": mpc,
        "dagger": (r0.networks[("dagger", last)], c["features"]),
        "bc": (r0.networks[("bc", last)], c["features"]),
    }
    for j, r in enumerate(results[1:], start=1):  # the other replicates' final networks: "<method>@<j>"
        for m in imitation.METHODS:
            controllers[f"{m}@{j}"] = (r.networks[(m, last)], c["features"])
    if train_br is not None:
        controllers["train_br"] = train_br
    if baseline is not None:
        controllers["ann_95v"] = (baseline["arrays"], baseline["features"])
        if baseline["expert"]:
            controllers["mpc_95v"] = make_expert(baseline["expert"])
    t0 = time.perf_counter()
    held_m, held_t = (
        imitation.heldout_metrics(
            controllers,
            heldout,
            mpc,
            plant,
            seed=c["seed"],
            band=c["band"],
            steady_window_s=c["steady_window_s"],
        )
        if heldout
        else (pd.DataFrame(), pd.DataFrame())
    )
    t_heldout = time.perf_counter() - t0
    verdicts = imitation.heldout_verdicts(held_m, reference="mpc") if heldout else []

    rounds = pd.concat([r.rounds.assign(replicate=j) for j, r in enumerate(results)], ignore_index=True)
    rounds = rounds[["replicate"] + [k for k in rounds.columns if k != "replicate"]]
    segs = pd.concat([r.eval_segments.assign(replicate=j) for j, r in enumerate(results)], ignore_index=True)
    labels = (
        pd.concat(
            [
                df.assign(method=m, replicate=j)
                for j, r in enumerate(results)
                for m, df in r.labels.items()
                if len(df)
            ],
            ignore_index=True,
        )
        if c["rounds"]
        else pd.DataFrame()
    )

    with stage:  # every write and the commit: a failure discards the staging
        out = stage.out()

        def put(df, name):
            artifact_io.write_parquet(df, out / name)

        put(rounds, "rounds.parquet")
        put(segs, "eval_segments.parquet")
        if len(abl):
            put(abl, "ablation.parquet")
        if len(held_m):
            put(held_m, "heldout_metrics.parquet")
            put(held_t, "heldout_traces.parquet")
        if len(labels):
            put(labels, "labels.parquet")
        Xte, yte = base["test"][c["features"]].to_numpy(), base["test"]["s_opt"].to_numpy()
        for m in imitation.METHODS:
            for r in range(last + 1):
                arrays = r0.networks[(m, r)]
                fit = r0.fits[(m, r)]
                meta = {
                    "model": "br",
                    "features": c["features"],
                    "seed": fit["seed"],
                    "stage": "dagger",
                    "method": m,
                    "round": r,
                    "boostnet_version": boostnet.__version__,
                    "config": experiment_config(cfg),
                }
                dirs = [out / m / f"round_{r}"] + ([out / m] if r == last else [])
                row = rounds[
                    (rounds["replicate"] == 0) & (rounds["method"] == m) & (rounds["round"] == r)
                ].iloc[0]
                metrics = {
                    "method": m,
                    "round": r,
                    "hidden": hidden,
                    "hidden_source": hidden_source,
                    "labels": int(row["labels"]),
                    "test_accuracy": network.accuracy(arrays, Xte, yte),
                    "val_accuracy": float(row["val_accuracy"]),
                    "confusion_matrix": network.confusion_matrix(arrays, Xte, yte),
                    "confusion_matrix_layout": "[[tn, fp], [fn, tp]] on the base test split, 1 = switch ON",
                    "mpc_agreement": float(row["mpc_agreement"]),
                    "gamma": fit["gamma"],
                    "n_params": fit["n_params"],
                    "epochs": fit["epochs"],
                    "stop_reason": fit["stop_reason"],
                }
                for d in dirs:
                    network.save_network(d, arrays, meta)
                    artifact_io.write_json(metrics, d / "metrics.json")
        meta = {
            "stage": "dagger",
            "boostnet_version": boostnet.__version__,
            "seed": c["seed"],
            "config": experiment_config(cfg),
            "hidden": hidden,
            "hidden_source": hidden_source,
            "features": c["features"],
            "methods": list(imitation.METHODS),
            "rounds": c["rounds"],
            "replicates": c["replicates"],
            "expert_reference": {j: r.expert_reference for j, r in enumerate(results)},
            "heldout": {s.name: s.to_dict() for s in heldout},
            "heldout_verdicts": verdicts,
            "controllers": {
                k: ("expert" if not isinstance(v, tuple) else "network") for k, v in controllers.items()
            },
            "baseline": baseline_info,
            "train_br_present": train_br is not None,
            "ablation_sets": ["+".join(f) for f in c["ablation"]],
            "ablation_skipped": c["ablation_skipped"],
        }
        artifact_io.write_json(
            {
                "dagger_s": t_dagger,
                "ablation_s": t_ablation,
                "heldout_s": t_heldout,
                "per_replicate": [r.timing for r in results],
            },
            out / "timing.json",
        )
        meta = stage.commit(meta)
    out = stage.root / "dagger"
    fin = rounds[rounds["round"] == last].groupby("method")[["mpc_agreement", "cl_match_share"]].mean()
    print(
        f"dagger: {c['replicates']} x {c['rounds']} rounds (hidden {hidden}) in {t_dagger:.1f} s; final agreement "
        + ", ".join(f"{m} {fin.loc[m, 'mpc_agreement']:.4f}" for m in imitation.METHODS if m in fin.index)
        + f"; ablation {t_ablation:.1f} s, held-out {t_heldout:.1f} s -> {out}"
    )
    return meta
