"""Using it (issue 18): the try command and the Python API, one-line command-line errors, a scenario
path without brackets, relative mismatch, scratch folders, no stray Hydra folders, the DVC guard."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario, parse_scenario

from .conftest import PAPER, PAPER_100UF, SCENARIO_DIR
from .report_fixture import write_fixtures
from .stagehelp import ROOT, make_cfg, run_stage

ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONDONTWRITEBYTECODE="1")
TINY = {
    "name": "tiny_step",
    "description": "40 ms at 95 V, the load 20 -> 10 ohm at 20 ms",
    "duration_s": 0.04,
    "vref_v": [[0.0, 95.0]],
    "load_ohm": [[0.0, 20.0], [0.02, 10.0]],
    "vin_v": [[0.0, 70.0]],
    "initial": {"vc_v": 95.0, "il_a": 6.5},
}


def py(*args, cwd=ROOT, timeout=300):
    return subprocess.run(
        [sys.executable, *args],
        cwd=cwd,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def one_line(r) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    return lines[0]


def evaluate(tmp_path, scenarios: str, controllers: str, *extra: str, data: str = "data") -> pd.DataFrame:
    """The evaluate stage as a user runs it, into ``tmp_path/data``; its metrics.parquet."""
    r = run_stage(
        "evaluate",
        f"evaluate.scenarios={scenarios}",
        f"evaluate.controllers={controllers}",
        "evaluate.literal_check=false",
        f"paths.data_dir={tmp_path / data}",
        f"paths.reports_dir={tmp_path / 'reports'}",
        *extra,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    return pd.read_parquet(tmp_path / data / "evaluate" / "metrics.parquet")


@pytest.fixture
def tiny(tmp_path) -> Path:
    p = tmp_path / "my scenario.yaml"  # a space: the path must survive the Hydra list it is put in
    p.write_text(yaml.safe_dump(TINY, sort_keys=False))
    return p


# --- python -m boostnet.try and boostnet.trial ------------------------------------------------------
def test_try_prints_the_table_writes_the_figure_and_gives_the_evaluate_stages_numbers(tiny, tmp_path):
    fig = tmp_path / "out" / "fig.png"
    r = py(
        "-m",
        "boostnet.try",
        str(tiny),
        "mpc",
        "pi_tuned",
        "--out",
        str(fig),
        "--data-dir",
        str(tmp_path / "none"),
    )
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert out[0] == f"tiny_step: {TINY['description']}"
    header = out[1].split()
    assert header[:3] == ["controller", "segment", "settle"] and header[-1] == "regulates"
    rows = [line for line in out if line.startswith(("mpc ", "pi_tuned "))]
    assert [row.split()[0] for row in rows] == ["mpc", "mpc", "pi_tuned", "pi_tuned"]  # two segments each
    assert out[-1] == f"figure: {fig}"
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 20_000

    # The oracle: the evaluate stage on the same scenario and controllers writes the same metrics.
    stage = evaluate(tmp_path, f"['{tiny}']", "[mpc,pi_tuned]")
    from boostnet.trial import run

    trial = run(["mpc", "pi_tuned"], str(tiny), data_dir=tmp_path / "none")
    pd.testing.assert_frame_equal(trial.metrics.reset_index(drop=True), stage.reset_index(drop=True))
    # ... and the printed table shows those numbers (ss err of segment 1, in V, 3 decimals).
    ss = trial.metric("mpc", "steady_state_error_v", 1)
    assert f"{ss:.3f}" in rows[1].split()
    assert set(trial.traces.columns) >= {"controller", "t_s", "vc_v", "il_a", "vref_v"}


def test_try_uses_the_trained_networks_when_there_and_says_how_to_make_them_when_not(tmp_path, tiny):
    from boostnet.trial import run

    empty = run(None, str(tiny), data_dir=tmp_path / "empty")  # default controllers: ann_br is skipped
    assert empty.controllers == ["mpc", "pi_tuned"]
    assert len(empty.notes) == 1 and "ann_br skipped" in empty.notes[0] and "make train" in empty.notes[0]
    r = py("-m", "boostnet.try", str(tiny), "ann_br", "--data-dir", str(tmp_path / "empty"))
    assert r.returncode == 2 and "empty/train is missing" in one_line(r) and "make train" in one_line(r)

    data = write_fixtures(tmp_path / "data")  # synthetic networks with their lineage records
    full = run(None, str(tiny), data_dir=data)
    assert full.controllers == ["mpc", "ann_br", "pi_tuned"] and not full.notes
    assert 0.0 <= full.metric("ann_br", "mpc_agreement") <= 1.0  # the ANN runs beside the expert


@pytest.mark.parametrize(
    "args, says",
    [
        (["nope_scenario"], "nope_scenario"),
        (["@", "mpc", "nocontroller"], "controller='nocontroller' is not allowed"),
        (["@", "mpc", "plant.lh=0.01"], "did you mean plant.l_h?"),
        (["@", "mpc", "plant=nope"], "plant=nope is not allowed: expected one of"),
        (["@", "mpc", "expert.horizon=0"], "expert.horizon"),
        (["@", "mpc", "mpc"], "distinct"),
        (["@", "mpc", "--dpi", "0"], "--dpi=0 is not allowed: expected an integer in 10..600"),
        (["@", "mpc", "--out", "/"], "--out='/' is not allowed: expected a file path"),
    ],
)
def test_try_refuses_bad_input_in_one_line(tiny, tmp_path, args, says):
    args = [str(tiny) if a == "@" else a for a in args]
    out = [] if "--out" in args else ["--out", str(tmp_path / "f.png")]
    r = py("-m", "boostnet.try", *args, *out)
    assert r.returncode == 2 and says in one_line(r), r.stderr
    assert not (tmp_path / "f.png").exists()


# --- Hydra's composition errors ----------------------------------------------------------------------
def test_a_hydra_typo_is_one_line_exit_2_before_anything_heavy_is_imported():
    r = py("-m", "stages.evaluate", "evaluate.controler=[mpc]")
    line = one_line(r)
    assert r.returncode == 2
    assert line.startswith("error: evaluate.controler=[mpc] is not allowed: expected a key of evaluate")
    assert "did you mean evaluate.controllers?" in line
    # Refused before the stage's own imports (pandas, the core, torch): the cost of a refusal is Hydra's.
    code = (
        "import runpy, sys\n"
        "sys.argv = ['evaluate', 'evaluate.controler=[mpc]']\n"
        "try:\n    runpy.run_module('stages.evaluate', run_name='__main__')\n"
        "except SystemExit as e:\n    code = e.code\n"
        "print(code, sorted(m for m in ('torch', 'pandas', 'boostnet.pipeline.runner') if m in sys.modules))"
    )
    assert py("-c", code).stdout.split("\n")[0] == "2 []"


@pytest.mark.parametrize(
    "overrides, multirun, says",
    [
        (["plant=nope"], False, "plant=nope is not allowed: expected one of ['paper', 'paper_100uF', "),
        (["seed=1,2"], False, "seed=1,2 is not allowed: expected one value"),
        (["evaluate.scenarios=[a,"], False, "'evaluate.scenarios=[a,' is not a valid override"),
        (["seed=0,1", "plant.lh=1"], True, "plant.lh=1 is not allowed"),
        (["+sweep=nope"], False, "+sweep=nope is not allowed: expected one of ['mismatch']"),
        (["nosuchkey=1"], False, "nosuchkey=1 is not allowed: expected a top-level key"),
    ],
)
def test_composition_errors_name_the_override(overrides, multirun, says):
    from boostnet.pipeline.entry import composition_error

    line = composition_error("config", overrides, multirun)
    assert line is not None and says in line and "\n" not in line


def test_overrides_that_compose_pass_the_check_sweeps_and_hydra_keys_included():
    from boostnet.pipeline.entry import composition_error, overrides_of

    ok = [
        "hydra/launcher=joblib",
        "seed=0,1",
        "+sweep=mismatch",
        "paths.seed_from=data",
        "hydra.sweep.dir=/tmp/s",
    ]
    assert composition_error("config", ok, multirun=True) is None
    assert composition_error("collect", ["sweep_dir=x"]) is None
    assert overrides_of(["--help"]) is None  # Hydra's own flags are Hydra's
    assert overrides_of(["-m", "a=1", "--cfg", "job"]) == (["a=1"], None, True)


# --- a single scenario path, without brackets ---------------------------------------------------------
def test_a_single_scenario_path_is_a_one_element_list(tiny, tmp_path):
    from boostnet.pipeline import settings

    st = settings.load(make_cfg(f"evaluate.scenarios={tiny.name}", "evaluate.controllers=mpc"))
    assert st.evaluate.scenarios == [tiny.name] and st.evaluate.controllers == ["mpc"]
    plain = tmp_path / "plain.yaml"  # no brackets and no quoting: a path Hydra takes as one string
    plain.write_text(tiny.read_text())
    m = evaluate(tmp_path, str(plain), "mpc", data="d")
    assert set(m["scenario"]) == {"tiny_step"} and set(m["controller"]) == {"mpc"}


# --- relative mismatch -----------------------------------------------------------------------------
def test_relative_mismatch_scales_whatever_plant_the_controllers_model():
    for model in (PAPER, PAPER_100UF):
        for name, f in (("mismatch_plus20", 1.2), ("mismatch_minus20", 0.8)):
            sc = load_scenario(name, SCENARIO_DIR)
            true = sc.true_plant(model)
            assert true["l_h"] == pytest.approx(f * model["l_h"], rel=1e-12)
            assert true["c_f"] == pytest.approx(
                f * model["c_f"], rel=1e-12
            )  # 120 uF on paper_100uF, not 0.12 F
            assert true["rl_ohm"] == model["rl_ohm"]


def test_a_relative_entry_simulates_exactly_as_its_absolute_value():
    from boostnet.controllers.fixed import FixedDuty
    from boostnet.simulation import simulate

    base = dict(TINY, duration_s=0.01, load_ohm=[[0.0, 20.0]])
    rel = parse_scenario(dict(base, name="rel", plant={"l_scale": 1.3, "c_scale": 0.7, "rl_scale": 2.0}))
    true = rel.true_plant(PAPER_100UF)
    ab = parse_scenario(dict(base, name="abs", plant=true))
    res = simulate([rel, ab], FixedDuty(duty=0.3), PAPER_100UF)
    np.testing.assert_array_equal(res.vc_v[:, 0], res.vc_v[:, 1])
    np.testing.assert_array_equal(res.il_a[:, 0], res.il_a[:, 1])
    nominal = simulate([parse_scenario(dict(base, name="nom"))], FixedDuty(duty=0.3), PAPER_100UF)
    assert np.max(np.abs(nominal.vc_v[:, 0] - res.vc_v[:, 0])) > 1.0  # the factors do change the plant


@pytest.mark.parametrize(
    "plant, says",
    [
        ({"l_h": 0.01, "l_scale": 1.2}, "plant.l_scale=1.2 is not allowed: expected either plant.l_h"),
        ({"c_scale": 0.0}, "plant.c_scale=0.0 is not allowed: expected a finite number > 0"),
        ({"c_scale": -1.0}, "plant.c_scale"),
        ({"x_scale": 1.0}, "plant.x_scale"),
    ],
)
def test_bad_relative_entries_are_refused(plant, says):
    with pytest.raises(ConfigError, match="^scenario tiny_step: ") as e:
        parse_scenario(dict(TINY, plant=plant))
    assert says in str(e.value)


def test_the_mismatch_sweep_scales_a_relative_scenario_again(tmp_path):
    from boostnet.pipeline.seeding import write_mismatch_scenarios

    (tmp_path / "shipped").mkdir()
    (tmp_path / "shipped" / "m.yaml").write_text(yaml.safe_dump(dict(TINY, name="m", plant={"c_scale": 1.2})))
    (out,) = write_mismatch_scenarios(
        [tmp_path / "job" / "m.yaml"], tmp_path / "shipped", PAPER_100UF, 1.0, 0.5
    )
    plant = yaml.safe_load(out.read_text())["plant"]
    assert plant == {"l_h": pytest.approx(PAPER_100UF["l_h"]), "c_f": pytest.approx(0.6 * PAPER_100UF["c_f"])}


# --- scratch folders, Hydra's folders ---------------------------------------------------------------
def test_seed_from_on_its_own_runs_one_stage_into_a_scratch_folder(tmp_path, tiny):
    source = write_fixtures(tmp_path / "data")
    before = {p: p.stat().st_mtime_ns for p in source.rglob("*") if p.is_file()}
    scratch = tmp_path / "scratch"
    r = run_stage(
        "evaluate",
        f"paths.data_dir={scratch}",
        f"paths.reports_dir={tmp_path / 'r'}",
        f"paths.seed_from={source}",
        f"evaluate.scenarios=['{tiny}']",
        "evaluate.controllers=[ann_br]",
        "evaluate.literal_check=false",
        "plant=paper_100uF",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert (scratch / "evaluate" / "metrics.parquet").is_file() and (scratch / "train" / "br").is_dir()
    assert "train" in json.loads((scratch / ".seeded.json").read_text())["stages"]
    assert {p: p.stat().st_mtime_ns for p in source.rglob("*") if p.is_file()} == before  # source untouched
    r = run_stage(
        "evaluate", f"paths.data_dir={tmp_path / 's2'}", f"paths.seed_from={tmp_path / 'r'}", cwd=tmp_path
    )
    assert r.returncode == 2 and "paths.seed_from" in one_line(r)


def test_a_stage_run_leaves_no_hydra_folder_behind(tmp_path):
    r = py("-m", "stages.split", f"paths.data_dir={tmp_path / 'd'}", cwd=tmp_path)  # refused: no simulate/
    assert r.returncode == 2
    # No outputs/<date>/<time>/, no .hydra/, no log file: only the (empty) data folder it checked.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"] and not any((tmp_path / "d").iterdir())


# --- make and DVC side by side -------------------------------------------------------------------------
def test_the_dvc_guard_names_artifacts_another_config_made(tmp_path):
    from omegaconf import OmegaConf

    from boostnet.pipeline.config import to_dict
    from boostnet.pipeline.dvc_guard import conflicts, main
    from boostnet.pipeline.lineage import stage_config

    full = to_dict(make_cfg())
    ci = to_dict(make_cfg("scale=ci"))
    meta = {"stage": "split", "config_read": stage_config(OmegaConf.create(full), "split")}
    (tmp_path / "data" / "split").mkdir(parents=True)
    (tmp_path / "data" / "split" / "meta.json").write_text(json.dumps(meta))
    assert conflicts(full, tmp_path / "data") == []
    (found,) = conflicts(ci, tmp_path / "data")
    assert "split was made with scale.name=full, params.yaml has scale.name=ci" in found
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(ci))
    assert main([str(tmp_path / "params.yaml"), str(tmp_path / "data")]) == 2


def test_a_stage_file_of_another_project_refuses_in_one_line(tmp_path):
    import shutil

    shutil.copytree(ROOT / "stages", tmp_path / "other" / "stages")
    shutil.copytree(ROOT / "conf", tmp_path / "other" / "conf")
    env = {k: v for k, v in ENV.items() if k != "PYTHONPATH"}
    r = subprocess.run(
        [sys.executable, str(tmp_path / "other" / "stages" / "split.py")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 2 and "is not the project of the boostnet package it imports" in one_line(r)


def test_the_docs_the_code_cites_are_in_the_repository():
    """Issue 18: the notes the README, the report and the code point to ship with the repository."""
    import re

    assert (ROOT / "docs" / "paper-notes.md").is_file() and (ROOT / "docs" / "contract.md").is_file()
    notes = (ROOT / "docs" / "paper-notes.md").read_text()
    sections = set(re.findall(r"^##+ (\d+(?:\.\d+)?)[. ]", notes, flags=re.M))
    files = [
        p for d in ("boostnet", "bench", "conf", "stages", "tests", "tools") for p in (ROOT / d).rglob("*.py")
    ]
    files += [*(ROOT / "conf").rglob("*.yaml"), ROOT / "README.md", *(ROOT / "docs").glob("*.md")]
    for path in files:
        text = path.read_text(encoding="utf-8")
        if path.name == "test_using.py":
            continue
        assert "PAPER-NOTES" not in text and "CONTRACT.md" not in text, path
        for sec in re.findall(r"docs/paper-notes\.md,? sections? (\d+(?:\.\d+)?)", text):
            assert sec in sections, (path, sec)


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
