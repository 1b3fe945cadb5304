"""search: hidden size x restarts grid for each model, validation accuracy, selection rule.

``search.epochs`` is the per-fit budget in the search for both models (BR: LM epochs, MLP: solver
iterations, i.e. max_iter); null = ``models.br.epochs`` / ``models.mlp.max_iter``. The final nets
(train stage) always get the full ``models.*`` budgets.

Writes ``search/results.parquet`` (one row per fit), ``search/selected.json`` (``{"hidden": int, ...}``;
deterministic) and ``search/timing.json`` (wall time; varies by run). In results.parquet every
column but ``fit_time_s`` is deterministic for a given config.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict

import pandas as pd

import boostnet
from boostnet import artifact_io
from boostnet.errors import within
from boostnet.text import plural

from . import settings
from .config import experiment_config
from .lineage import StageRun
from .paths import data_dir


def search_settings(st: settings.Settings) -> dict:
    """What the search needs from the settings, with each model's hyperparameters at the search budget."""
    from boostnet.learning import search as grid  # torch: imported once the inputs are known to exist

    c = {"seed": st.seed, "features": list(st.features), **asdict(st.search)}
    with within("models"):
        c["params"] = {m: grid.model_params(asdict(st.models), m, c["epochs"]) for m in c["models"]}
    return c


def run(cfg) -> dict:
    st = settings.load(cfg)
    stage = StageRun(cfg, "search")
    # The inputs first: a missing or broken split is refused before torch is imported (seconds).
    frames = {
        p: stage.parquet(f"split/{p}.parquet", "split", artifact_io.SAMPLE_COLUMNS) for p in ("train", "val")
    }
    from boostnet.learning import search as grid

    c = search_settings(st)
    data = grid.load_split(frames, c["features"])
    tasks = [(m, h, c["seed"] + j) for m in c["models"] for h in c["hidden"] for j in range(c["seeds"])]
    t0 = time.perf_counter()
    rows = grid.run_fits(
        tasks, c["params"], data, n_jobs=c["n_jobs"], progress=c["progress"], keep=True, desc="search"
    )
    wall = time.perf_counter() - t0
    results = grid.results_frame(rows)
    offline = "best" if c["rule"] == "best" else "one_se"
    sel = grid.select_hidden(results, c["select_by"], offline)
    t1 = time.perf_counter()
    cl_rows, rules = closed_loop_selection(st, c, data, rows, sel)
    cl_wall = time.perf_counter() - t1
    sel["hidden"] = rules[c["rule"]]["hidden"]
    # Each model's own size (search.per_model): the baseline chosen by the rule that chose BR's, not
    # handed BR's size; with per_model=false every model gets select_by's size.
    by_model = {}
    for m in c["models"]:
        if m == c["select_by"] or not c["per_model"]:
            by_model[m] = sel["hidden"]
        elif c["rule"] == "closed_loop":
            by_model[m] = rules["closed_loop_by_model"][m]["hidden"]
        else:
            by_model[m] = int(grid.select_hidden(results, m, offline)["hidden"])
    sel["hidden_by_model"] = by_model
    sel["rule"] = c["rule"]
    sel["rules"] = rules
    sel.update(
        {
            "stage": "search",
            "boostnet_version": boostnet.__version__,
            "config": experiment_config(cfg),
            "budget": {m: (p["epochs"] if m == "br" else p["max_iter"]) for m, p in c["params"].items()},
            "rows": {p: len(y) for p, (_, y) in data.items()},
        }
    )
    # What selected.json holds, returned as it reads back (an infinite margin use, a diverged
    # candidate's, is null there)
    sel = json.loads(artifact_io.dumps_json(sel))
    with stage:
        artifact_io.write_parquet(results, stage.out() / "results.parquet")
        artifact_io.write_json(sel, stage.out() / "selected.json")
        artifact_io.write_parquet(cl_rows, stage.out() / "closed_loop.parquet")
        artifact_io.write_json(
            {
                "wall_time_s": wall,
                "closed_loop_s": cl_wall,
                "fits": len(tasks),
                "n_jobs": c["n_jobs"],
                "fit_time_s_total": float(results["fit_time_s"].sum()),
            },
            stage.out() / "timing.json",
        )
        stage.commit()
    out = data_dir(cfg) / "search"
    print(
        f"search: {plural(len(tasks), 'fit')} in {wall:.1f} s, closed-loop selection in {cl_wall:.1f} s; selected "
        f"hidden={sel['hidden']} ({c['rule']} on {c['select_by']}; per model {sel['hidden_by_model']}; one_se {rules['one_se']['hidden']}, "
        f"best {rules['best']['hidden']}, paper {grid.PAPER_HIDDEN}) -> {out}"
    )
    return sel


CL_COLUMNS = (
    "phase",
    "model",
    "hidden",
    "seed",
    "budget",
    "val_accuracy",
    "train_accuracy",
    "passed",
    "worst_use",
    "n_failed",
    "failures",
)


def closed_loop_selection(st, c: dict, data: dict, grid_rows: list[dict], offline: dict):
    """Every candidate in closed loop on the validation scenarios, and each rule's pick.

    Candidates: the grid's fits (phase ``grid``, the search budget) and, for the closed-loop rule,
    ``train.restarts`` fits per size at the training budget (phase ``train_budget``, the seeds and
    budget the train stage uses), size by size from the smallest until one restart meets
    ``imitation.margins``. The offline rules' sizes (one_se, best) are fitted the same way, their
    restart kept by validation accuracy as the paper's pipeline keeps it. Returns (the candidates'
    table, ``{rule: {hidden, seed, passed, worst_use, ...}}``)."""
    from boostnet.learning import search as grid

    from . import selection

    scen = selection.validation_scenarios(st)
    expert = selection.expert_metrics(st, scen)
    feats = c["features"]
    frames = []

    def judge(rows, phase, params):
        _, summ = selection.judge([r["_arrays"] for r in rows], feats, st, scen, expert)
        keep = ("model", "hidden", "seed", "val_accuracy", "train_accuracy")
        df = pd.DataFrame([{k: r[k] for k in keep} for r in rows])
        df["budget"] = [_budget(params, r["model"]) for r in rows]
        df = pd.concat([df, summ.drop(columns="candidate")], axis=1).assign(phase=phase)
        frames.append(df[list(CL_COLUMNS)])
        return df

    judge(grid_rows, "grid", c["params"])
    by = c["select_by"]
    fitted: dict[str, dict[int, pd.DataFrame]] = {}

    def fit_size(h, m=by):
        done = fitted.setdefault(m, {})
        if h not in done:
            params = {m: grid.model_params(asdict(st.models), m)}  # the training budget
            tasks = [(m, h, c["seed"] + j) for j in range(st.train.restarts)]
            rows = grid.run_fits(
                tasks, params, data, n_jobs=c["n_jobs"], keep=True, desc=f"closed loop {m} h={h}"
            )
            done[h] = judge(rows, "train_budget", params)
        return done[h]

    def closed_loop_rule(m):
        chosen = None
        for h in sorted(c["hidden"]):
            if fit_size(h, m)["passed"].any():
                chosen = h
                break
        if chosen is None:  # nothing met the margins: the size of the candidate closest to them
            allc = pd.concat(list(fitted[m].values()), ignore_index=True)
            chosen = int(allc.sort_values(["worst_use", "hidden"], kind="stable")["hidden"].iloc[0])
        df = fitted[m][chosen].reset_index(drop=True)
        k, ok = selection.pick(df.assign(candidate=range(len(df))))
        return _rule_row(df.iloc[k], ok, "the smallest size whose best restart meets the margins")

    rules = {"closed_loop": closed_loop_rule(by)}
    for rule, h in (("one_se", offline["hidden"]), ("best", offline["best_hidden"])):
        df = fit_size(int(h)).reset_index(drop=True)
        k = int(df["val_accuracy"].to_numpy().argmax())  # the first best: lowest seed on ties
        rules[rule] = _rule_row(df.iloc[k], bool(df["passed"].iloc[k]), "restart kept by val_accuracy")
    # The same closed-loop rule on the grid's fits (search budget, search.seeds restarts): does the
    # shorter budget change the choice?
    g = frames[0]
    g = g[g["model"] == by]
    ok_sizes = sorted(g.loc[g["passed"], "hidden"].unique())
    rules["closed_loop_search_budget"] = {
        "hidden": int(ok_sizes[0]) if ok_sizes else None,
        "note": "the closed-loop rule on the grid's own fits (search.epochs, search.seeds restarts)",
    }
    if c["per_model"] and c["rule"] == "closed_loop":
        # The other models (the MLP baseline) by the same rule on their grid fits, which ran in closed
        # loop above: no further fits (the train stage then fits train.restarts at its budget and
        # keeps the closed-loop best, as for BR).
        rules["closed_loop_by_model"] = {by: rules["closed_loop"]}
        for m in c["models"]:
            if m != by:
                rules["closed_loop_by_model"][m] = _grid_rule(frames[0], m)
    return pd.concat(frames, ignore_index=True), rules


def _grid_rule(grid: pd.DataFrame, m: str) -> dict:
    """The closed-loop rule on one model's grid fits: the smallest size with a restart within the
    margins, its restart by the smallest worst margin use; none within: the closest candidate."""
    g = grid[grid["model"] == m].sort_values(["hidden", "seed"], kind="stable").reset_index(drop=True)
    ok = g[g["passed"]]
    if len(ok):
        h = int(ok["hidden"].iloc[0])
        r = ok[ok["hidden"] == h].sort_values(["worst_use", "seed"], kind="stable").iloc[0]
        return _rule_row(r, True, "the smallest size with a grid restart within the margins (search budget)")
    r = g.sort_values(["worst_use", "hidden", "seed"], kind="stable").iloc[0]
    return _rule_row(r, False, "no grid restart within the margins: the closest one's size (search budget)")


def _budget(params: dict, model: str) -> int:
    return int(params[model]["epochs" if model == "br" else "max_iter"])


def _rule_row(r, passed: bool, how: str) -> dict:
    return {
        "hidden": int(r["hidden"]),
        "seed": int(r["seed"]),
        "val_accuracy": float(r["val_accuracy"]),
        "passed": bool(passed),
        "worst_use": float(r["worst_use"]),
        "failures": str(r["failures"]),
        "how": how,
    }
