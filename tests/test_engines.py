"""The engines around the stages: make (incremental), Hydra multirun (joblib, submitit_local), DVC.

Everything runs in a temporary copy of the project (sources and configs only) at scale=ci with a
smaller grid search, so data/, reports/ and outputs/ of the checkout are never touched and edits
made elsewhere meanwhile do not disturb the timestamps. About 2.5 minutes on 2 cores, most of it
the two full pipeline runs (make, dvc repro).
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from .stagehelp import ROOT, make_cfg
from .test_pipeline_layer import import_graph, module_files

STAGES = ("simulate", "split", "search", "train", "evaluate", "export", "cost", "report", "plots")
# Each stage's body (boostnet.pipeline.graph declares it); the entry stages/<stage>.py calls it.
BODY = {
    "simulate": "boostnet.pipeline.simulate",
    "split": "boostnet.pipeline.split",
    "search": "boostnet.pipeline.search",
    "train": "boostnet.pipeline.train",
    "evaluate": "boostnet.pipeline.evaluate",
    "export": "boostnet.export.stage",
    "cost": "boostnet.pipeline.cost",
    "report": "boostnet.report.stage",
    "plots": "boostnet.report.plots",
}
# Whole-config checks every stage runs first: they can refuse a config, never change an artifact.
VALIDATION_ONLY = ("boostnet.pipeline.runner",)
COPIED = (
    "boostnet",
    "stages",
    "conf",
    "Makefile",
    "stages.mk",
    "dvc.yaml",
    "params.yaml",
    ".dvcignore",
    "pyproject.toml",
)
CI = ["scale=ci", "search.hidden=[2,4]", "search.seeds=1", "export.closed_loop=[paper_normal]"]
# dvc's bookkeeping needs every stage, not the grid: one size, one restart, one evaluate scenario
DVC_SMALL = ["search.hidden=[2]", "train.restarts=1", "evaluate.scenarios=[paper_normal]"]
ENV = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")


def mtimes(folder: Path) -> dict:
    """Every file under ``folder`` with its modification time: equal snapshots = nothing written."""
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


def copy_project(dest: Path) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif src.is_file():
            shutil.copy2(src, dest / name)
    return dest


def make(cwd: Path, *args: str, check: bool = True, timeout: int = 600) -> subprocess.CompletedProcess:
    """make in ``cwd`` with this interpreter, never (re)installing."""
    cmd = ["make", "--no-print-directory", "-o", ".venv/.installed", f"PY={sys.executable}", *args]
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=ENV, check=False)
    if check:
        assert r.returncode == 0, f"{' '.join(cmd)}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


def stages_run(out: str) -> list[str]:
    """Stage modules a make output (or dry run) runs, in order."""
    found = []
    for line in out.splitlines():
        for word in line.split():
            if word.startswith("stages.") and word not in found:
                found.append(word)
    return found


def make_vars(*names: str) -> dict[str, list[str]]:
    r = subprocess.run(
        [
            "make",
            "-s",
            "--no-print-directory",
            "--eval",
            "print-%: ; @echo $($*)",
            *(f"print-{n}" for n in names),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    return {n: line.split() for n, line in zip(names, r.stdout.splitlines())}


# --- The dependency lists: what each stage imports ---------------------------------------------
def import_closure(module: str) -> set[str]:
    """Project files ``module`` imports, transitively, at any depth (lazy imports included).

    From the test's own import parser (tests/test_pipeline_layer.py), not the stage graph's; import
    statements only, as the stage graph's scan reads them (a module named in a string is not run
    by the import: the registry's controller targets are checked by the layer test).
    """
    graph = import_graph(ROOT, strings=False)
    seen, todo = set(), [module]
    while todo:
        mod = todo.pop()
        if mod in seen or mod.startswith(VALIDATION_ONLY):
            continue
        seen.add(mod)
        todo += sorted(graph.get(mod, ()))
    files = module_files(ROOT)
    return {files[m].relative_to(ROOT).as_posix() for m in seen}


def test_make_and_dvc_deps_cover_every_import():
    listed = make_vars(*(f"SRC_{s}" for s in STAGES))
    dvc = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for s in STAGES:
        need = import_closure(BODY[s]) | {f"stages/{s}.py"}
        missing = need - set(listed[f"SRC_{s}"])
        assert not missing, f"Makefile SRC_{s} lacks {sorted(missing)} (imported by {BODY[s]})"
        deps = [d for d in dvc[s]["deps"] if isinstance(d, str)]
        missing = {f for f in need if not any(f == d or f.startswith(d.rstrip("/") + "/") for d in deps)}
        assert not missing, f"dvc.yaml stage {s} deps lack {sorted(missing)}"


def test_make_keys_are_dvc_params():
    keys = make_vars(*(f"KEYS_{s}" for s in STAGES))
    dvc = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for s in STAGES:
        # make re-runs a stage on a change anywhere in a section it reads one key of (train.restarts)
        roots = dict.fromkeys(p.split(".")[0] for p in dvc[s].get("params", []))
        assert sorted(roots) == sorted(keys[f"KEYS_{s}"]), s


def test_params_yaml_is_the_composed_config():
    """params.yaml (what DVC's stages read) must be conf/ composed: `make params` rewrites it."""
    from omegaconf import OmegaConf

    cfg = make_cfg()
    OmegaConf.resolve(cfg)
    assert (ROOT / "params.yaml").read_text() == OmegaConf.to_yaml(cfg), (
        "params.yaml is stale: run `make params`"
    )


def test_make_paths_follow_data_and_args(tmp_path):
    out = make(ROOT, "-n", "simulate", f"DATA={tmp_path}/d", f"REPORTS={tmp_path}/r").stdout
    assert f"paths.data_dir={tmp_path}/d paths.reports_dir={tmp_path}/r" in out
    out = make(ROOT, "-n", "simulate", f"ARGS=paths.data_dir={tmp_path}/x scale=ci").stdout
    assert f"paths.data_dir={tmp_path}/x paths.reports_dir=reports scale=ci" in out
    r = make(ROOT, "-n", "simulate", f"DATA={tmp_path}/d", f"ARGS=paths.data_dir={tmp_path}/x", check=False)
    assert r.returncode != 0 and "give one of them" in r.stderr
    assert not (tmp_path / "d").exists()  # a dry run writes nothing, not even the override stamps


# --- make all, twice ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def project(tmp_path_factory):
    # BOOSTNET_CI_PROJECT (CI): the copy goes there and stays, so that CI checks the report of this
    # make all and runs its later steps (notebook, try, microgrid, bus) on its data instead of
    # making the same ci-scale pipeline a second time.
    keep = os.environ.get("BOOSTNET_CI_PROJECT")
    if keep:
        if Path(keep).exists() and any(Path(keep).iterdir()):
            pytest.fail(f"BOOSTNET_CI_PROJECT={keep} is not empty", pytrace=False)
        return copy_project(Path(keep))
    return copy_project(tmp_path_factory.mktemp("project"))


@pytest.fixture(scope="module")
def pipeline(project):
    """``make all`` at scale=ci in the copy; returns (project, make arguments, output)."""
    args = [f"ARGS={' '.join(CI)} hydra.run.dir={project / 'outputs' / 'run'}"]
    if shutil.which("make") is None:
        pytest.skip("no make")
    t0 = time.perf_counter()
    r = make(project, "all", *args)
    return project, args, r.stdout, time.perf_counter() - t0


def test_make_all_runs_every_stage_then_nothing(pipeline):
    project, args, out, _ = pipeline
    assert stages_run(out) == [
        f"stages.{s}"
        for s in ("simulate", "split", "search", "train", "evaluate", "cost", "report", "export", "plots")
    ]
    for f in (
        "data/simulate/samples.parquet",
        "data/evaluate/metrics.parquet",
        "data/export/br/verification.json",
        "data/cost/decision_cost.json",
        "reports/report.html",
        "reports/metrics.json",
        "reports/plots/search.csv",
    ):
        assert (project / f).is_file(), f
    t0 = time.perf_counter()
    again = make(project, "all", *args)
    elapsed = time.perf_counter() - t0
    assert stages_run(again.stdout) == [] and "Nothing to be done" in again.stdout, again.stdout
    assert elapsed < 3.0, f"second make all took {elapsed:.1f} s"
    assert make(project, "-q", "all", *args, check=False).returncode == 0


def test_ci_scale_network_performs_like_the_mpc_in_closed_loop(pipeline):
    """Issue 29: the network the pipeline selects in closed loop meets the margins on the paper's
    scenarios at ci scale, as at full scale (docs/pipeline.md, "Choosing the network in closed loop")."""
    project = pipeline[0]
    claims = {c["key"]: c for c in json.loads((project / "reports" / "claims.json").read_text())["claims"]}
    sel = json.loads((project / "data" / "search" / "selected.json").read_text())
    assert sel["rule"] == "closed_loop" and sel["rules"]["closed_loop"]["passed"], sel["rules"]
    assert claims["like_mpc"]["verdict"] == "reproduced", claims["like_mpc"]


def test_make_reruns_only_what_depends_on_a_change(pipeline):
    project, args, _, _ = pipeline
    after = {
        "conf/controllers/default.yaml": ["stages.evaluate", "stages.report", "stages.plots"],
        "boostnet/report/figures.py": ["stages.report"],
        "conf/scenario/train.yaml": [
            f"stages.{s}"
            for s in ("simulate", "split", "search", "train", "evaluate", "cost", "report", "export")
        ]
        + ["stages.plots"],
        "stages/train.py": [
            "stages.train",
            "stages.evaluate",
            "stages.cost",
            "stages.report",
            "stages.export",
            "stages.plots",
        ],
    }
    for changed, expected in after.items():
        assert stages_run(make(project, "-n", "-W", changed, "all", *args).stdout) == expected, changed
    # An override in ARGS re-runs the stages that read its key (a dry run writes nothing).
    more = [f"{args[0]} controllers.fixed_duty.duty=0.35"]
    assert stages_run(make(project, "-n", "all", *more).stdout) == [
        "stages.evaluate",
        "stages.report",
        "stages.plots",
    ]
    assert make(project, "-q", "all", *args, check=False).returncode == 0


def test_dvc_repro_refuses_to_replace_what_make_made_with_another_config(pipeline):
    """Issue 18: make all, then make dvc-repro with another config: refused in one line before
    anything runs; the report, the artifacts and params.yaml stay as they were, no .dvc/ appears."""
    project, args, _, _ = pipeline
    dvc = shutil.which("dvc", path=str(Path(sys.executable).parent)) or shutil.which("dvc")
    if dvc is None:
        pytest.skip("dvc is not installed (pip install -e '.[dvc]')")
    before = {**mtimes(project / "data"), **mtimes(project / "reports")}
    params = (project / "params.yaml").read_bytes()
    r = make(project, "dvc-repro", f"DVC={dvc}", f"ARGS={' '.join(CI)} seed=1", check=False)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert r.returncode != 0 and len(lines) == 1, r.stdout + r.stderr
    assert (
        "was made with seed=0, params.yaml has seed=1" in lines[0]
        and "dvc repro would replace them" in lines[0]
    )
    assert {**mtimes(project / "data"), **mtimes(project / "reports")} == before
    assert (project / "params.yaml").read_bytes() == params and not (project / ".dvc").exists()
    assert not (project / "params.yaml.tmp").exists()


# --- Hydra multirun ------------------------------------------------------------------------------
def hydra(project: Path, stage: str, *overrides: str, timeout: int = 300) -> subprocess.CompletedProcess:
    r = subprocess.run(
        [sys.executable, "-m", f"stages.{stage}", "-m", *overrides],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENV,
        check=False,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


def test_joblib_sweep_of_one_stage_into_its_own_folders(pipeline, tmp_path):
    """The shipped example sweep (make sweep), 2 of its points, then collect."""
    project, _, _, _ = pipeline
    data = project / "data"
    before = mtimes(data)
    sweep = tmp_path / "sweep"
    hydra(
        project,
        "evaluate",
        "+sweep=mismatch",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={sweep}",
        f"paths.seed_from={data}",
        "scale=ci",
        "mismatch.l_scale=0.8,1.2",
        "mismatch.c_scale=1.0",
    )
    jobs = sorted(p.parent.parent for p in sweep.rglob(".hydra/overrides.yaml"))
    assert [j.name for j in jobs] == [
        f"mismatch.c_scale=1.0,mismatch.l_scale={v},scale=ci" for v in ("0.8", "1.2")
    ]
    for job, l_scale in zip(jobs, (0.8, 1.2)):
        assert (job / "data" / "evaluate" / "metrics.parquet").is_file()
        meta = json.loads((job / "data" / "evaluate" / "meta.json").read_text())
        assert meta["scenarios"]["paper_load_double"]["plant"]["l_h"] == pytest.approx(0.01 * l_scale)
    assert mtimes(data) == before  # seed source untouched

    r = subprocess.run(
        [sys.executable, "-m", "stages.collect", f"sweep_dir={sweep}"],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=120,
        env=ENV,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    out = sweep / "collect"
    table = pd.read_parquet(out / "sweep.parquet")
    assert {
        "job",
        "mismatch.l_scale",
        "mismatch.c_scale",
        "stage",
        "controller",
        "scenario",
        "segment",
        "metric",
        "value",
    } <= set(table.columns)
    assert sorted(table["mismatch.l_scale"].unique()) == [0.8, 1.2]
    assert set(table["stage"]) == {"evaluate"}  # the seeded train/ etc. are not the jobs' results
    iae = (
        table[(table.metric == "iae_vs") & (table.controller == "mpc")]
        .groupby("mismatch.l_scale")["value"]
        .sum()
    )
    assert iae[0.8] != iae[1.2]
    md = (out / "summary.md").read_text()
    assert "swept: `mismatch.l_scale` (0.8, 1.2)" in md and "![sweep](sweep.png)" in md
    assert (out / "sweep.png").stat().st_size > 1000


def test_submitit_local_sweep_of_the_first_stage(project, tmp_path):
    if importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is None:
        pytest.skip("hydra-submitit-launcher is not installed")
    data = project / "data"
    before = mtimes(data)
    sweep = tmp_path / "sweep"
    hydra(
        project,
        "simulate",
        "paths=sweep",
        "hydra/launcher=submitit_local",
        f"hydra.sweep.dir={sweep}",
        "scale=ci",
        "simulate.duration_s=0.02",
        "seed=0,1",
    )
    samples = [
        pd.read_parquet(
            sweep / f"scale=ci,seed={s},simulate.duration_s=0.02" / "data" / "simulate" / "samples.parquet"
        )
        for s in (0, 1)
    ]
    assert [len(df) for df in samples] == [401, 401]  # 20 ms at 20 kHz
    assert (sweep / ".submitit").is_dir()  # the jobs ran through submitit
    assert mtimes(data) == before


# --- DVC -------------------------------------------------------------------------------------------
def test_seeding_copies_what_the_stage_reads_dagger_included(tmp_path):
    """A seeded job gets its stage's upstream folders from the source; dagger/ only where it exists."""
    from boostnet.pipeline import seeding as sweep

    src = tmp_path / "src"
    for up in ("simulate", "split", "search", "train", "evaluate", "dagger"):
        (src / up).mkdir(parents=True)
        (src / up / "meta.json").write_text("{}")
    assert sweep.seed_inputs("evaluate", src, tmp_path / "job") == [
        "simulate",
        "split",
        "search",
        "train",
        "dagger",
    ]
    assert (tmp_path / "job" / "dagger" / "meta.json").is_file() and not (
        tmp_path / "job" / "evaluate"
    ).exists()
    (src / "dagger" / "meta.json").unlink()
    (src / "dagger").rmdir()
    assert "dagger" not in sweep.seed_inputs("report", src, tmp_path / "job2")
    assert sweep.seed_inputs("export", src, tmp_path / "job3") == ["simulate", "split", "search", "train"]


def test_a_refusal_inside_a_submitit_job_raises_so_the_submitting_side_sees_it(tmp_path, monkeypatch):
    """Without SLURM accounting a job that exits without a result looks unfinished forever
    (submitit polls sacct): inside a submitit job the one-line refusal is raised instead."""
    from boostnet.pipeline.runner import StageRefused, main

    cfg = make_cfg(f"paths.data_dir={tmp_path / 'd'}")
    with pytest.raises(SystemExit) as e:
        main("split", cfg)  # no simulate/: refused
    assert e.value.code == 2
    monkeypatch.setenv("SUBMITIT_EXECUTOR", "slurm")
    with pytest.raises(StageRefused, match=r"simulate is missing.*\(exit status 2\)"):
        main("split", cfg)
