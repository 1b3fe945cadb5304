"""Issue 32, item 1: make refuses to re-run stages in a data folder that another config made.

``make sweep DATA=<a scale=ci folder>`` with ``ARGS=scale=ci`` forgotten rebuilt that folder at full
scale. Now make compares each stage folder's recorded config (meta.json's ``config_read``) with the
one it is about to run, before anything is written: a key that differs and that the overrides do
not set is refused in one line (exit 2); a key the overrides set, or ``FORCE=1``, re-runs.

A small data folder (simulate and split at scale=ci, 20 ms of samples) is made once by make in a
temporary copy of the project; every refusal is checked against the mtimes of all its files.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from .test_engines import copy_project, make, mtimes, stages_run

MADE = ["scale=ci", "simulate.duration_s=0.02"]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(project copy, data folder, hydra override): simulate and split made by make at MADE."""
    if shutil.which("make") is None:
        pytest.skip("no make")
    tmp = tmp_path_factory.mktemp("guard")
    project = copy_project(tmp / "project")
    data = tmp / "data"
    hydra = f"hydra.run.dir={tmp / 'hydra'}"
    make(
        project,
        "split",
        f"DATA={data}",
        f"REPORTS={tmp / 'reports'}",
        f"ARGS={' '.join(MADE)} {hydra}",
        timeout=300,
    )
    assert json.loads((data / "simulate" / "meta.json").read_text())["config_read"]["scale"] == {"name": "ci"}
    return project, data, hydra


def _refusal(r) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stdout + r.stderr
    assert stages_run(r.stdout) == [], r.stdout
    return lines[0]


def test_make_sweep_with_a_forgotten_scale_is_refused_and_writes_nothing(made, tmp_path):
    """The case of the issue, for real (not a dry run): make sweep on a scale=ci folder without ARGS."""
    project, data, _ = made
    before = mtimes(data)
    reports, sweep = tmp_path / "reports", tmp_path / "sweep"
    r = make(
        project,
        "sweep",
        f"DATA={data}",
        f"REPORTS={reports}",
        f"SWEEP_DIR={sweep}",
        "FORCE=",
        check=False,
        timeout=120,
    )
    line = _refusal(r)
    assert f"{data}/simulate was made with scale.name=ci, this make has scale.name=full" in line, line
    assert "simulate.duration_s: 0.02 -> null" in line and "make refuses to re-run 'simulate'" in line
    assert 'give ARGS="scale=ci simulate.duration_s=0.02"' in line and "FORCE=1" in line, line
    assert mtimes(data) == before  # not a sample, not a split file, not a stamp of .make/
    assert not reports.exists() and not sweep.exists()
    assert not (project / "reports" / "report.html").exists()


@pytest.mark.parametrize(
    "goal",
    [
        "all",
        "simulate",
        "split",
        "search",
        "train",
        "evaluate",
        "export",
        "report",
        "plots",
        "sweep",
        "general",
    ],
)
def test_every_target_that_re_runs_stages_refuses_a_forgotten_override(made, goal):
    """A dry run is refused too (the guard runs before make plans anything): the per-stage targets,
    all, sweep and general."""
    project, data, hydra = made
    before = mtimes(data)
    r = make(
        project, "-n", goal, f"DATA={data}", f"ARGS=scale=ci {hydra}", "FORCE=", check=False, timeout=120
    )
    line = _refusal(r)
    assert "was made with simulate.duration_s=0.02, this make has simulate.duration_s=0.3" in line, line
    assert "add simulate.duration_s=0.02 to ARGS" not in line  # it has the stamp: the whole ARGS of then
    assert mtimes(data) == before


def test_make_long_refuses_before_its_first_stage(made, tmp_path):
    """make long re-runs every stage of its folders unconditionally: its guard is its first line."""
    project, data, hydra = made
    long_data = tmp_path / "long"
    shutil.copytree(data, long_data)
    before = mtimes(long_data)
    r = make(
        project,
        "long",
        f"LONG_DATA={long_data}",
        f"LONG_REPORTS={tmp_path / 'lr'}",
        f"ARGS={hydra}",
        "FORCE=",
        check=False,
        timeout=120,
    )
    assert r.returncode == 2 and "== long" not in r.stdout, r.stdout + r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and f"{long_data}/simulate was made with scale.name=ci" in errors[0], r.stderr
    assert mtimes(long_data) == before and not (tmp_path / "lr").exists()


def test_an_override_that_sets_the_key_or_force_re_runs(made, tmp_path):
    """An explicit override is an intended change: make re-runs the stages that read it (dry run:
    simulate and split), and for real in a copy of the folder (the new value recorded). FORCE=1
    re-runs without the check."""
    project, data, hydra = made
    before = mtimes(data)
    for args, extra in (
        (f"scale=ci simulate.duration_s=0.03 {hydra}", []),
        (f"scale=full simulate.duration_s=0.02 {hydra}", []),  # scale=full decides scale.name and what ci set
        (hydra, ["FORCE=1"]),
    ):
        r = make(project, "-n", "split", f"DATA={data}", f"ARGS={args}", *extra, timeout=120)
        assert stages_run(r.stdout) == ["stages.simulate", "stages.split"], args
    assert mtimes(data) == before
    copy = tmp_path / "data"
    shutil.copytree(data, copy)
    make(
        project,
        "split",
        f"DATA={copy}",
        f"REPORTS={tmp_path / 'r'}",
        f"ARGS=scale=ci simulate.duration_s=0.03 {hydra}",
        timeout=300,
    )
    assert (
        json.loads((copy / "simulate" / "meta.json").read_text())["config_read"]["simulate"]["duration_s"]
        == 0.03
    )
    assert (copy / ".make" / "simulate.args").read_text().split() == ["scale=ci", "simulate.duration_s=0.03"]


def test_the_same_overrides_run_nothing_and_need_no_check(made):
    project, data, hydra = made
    r = make(project, "-n", "split", f"DATA={data}", f"ARGS={' '.join(MADE)} {hydra}", timeout=120)
    assert stages_run(r.stdout) == [] and "Nothing to be done" in r.stdout, r.stdout


# --- The rule, without make ---------------------------------------------------------------------
def _line(data: Path, *overrides: str):
    from boostnet.pipeline.make_guard import refusal

    return refusal(data, ["simulate", "split"], [f"paths.data_dir={data}", *overrides])


def test_the_rule_typed_keys_and_group_choices(made):
    _, data, _ = made
    assert _line(data, *MADE) is None
    assert _line(data, "scale=ci", "simulate.duration_s=0.5") is None  # the key typed
    assert _line(data, "scale=ci", "simulate.duration_s=0.02", "seed=3") is None  # seed typed
    # scale=full decides scale.name (another option gives ci back); the duration is typed
    assert _line(data, "scale=full", "simulate.duration_s=0.02") is None
    # scale=ci given as it was made decides nothing: the forgotten duration is refused
    assert "was made with simulate.duration_s=0.02, this make has simulate.duration_s=0.3" in _line(
        data, "scale=ci"
    )
    # a group choice of another group does not cover the forgotten scale
    line = _line(data, "simulate.duration_s=0.02", "plant=paper_100uF")
    assert "was made with scale.name=ci, this make has scale.name=full" in line and "(scale=full)" in line
    # overrides that do not compose: the stage's own line, said before anything runs
    line = _line(data, "scale=ci", "simulate.duraton_s=0.02")
    assert (
        line.startswith("simulate.duraton_s=0.02 is not allowed")
        and "did you mean simulate.duration_s?" in line
    )


def test_the_guard_on_its_own_exits_2_and_leaves_a_folder_without_records_alone(made, tmp_path, capsys):
    from boostnet.pipeline.make_guard import main

    _, data, _ = made
    assert main([str(data), "simulate", "split", "--", f"paths.data_dir={data}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {data}/simulate was made with scale.name=ci"), err
    assert main(["--make", str(data), "simulate", "--", f"paths.data_dir={data}"]) == 0
    out = capsys.readouterr().out.strip()
    assert out.startswith(f"{data}/simulate was made with") and "error:" not in out
    # a folder with no meta.json (or a broken one) has nothing to keep: no refusal
    (tmp_path / "simulate").mkdir()
    (tmp_path / "simulate" / "meta.json").write_text("{not json")
    assert main([str(tmp_path), "simulate", "split", "--", f"paths.data_dir={tmp_path}"]) == 0
    assert main([str(data), "nosuchstage"]) == 2
    assert "stage='nosuchstage' is not allowed" in capsys.readouterr().err


def test_a_fresh_clone_without_a_venv_or_records_is_not_stopped_by_the_guard(tmp_path):
    """The first `make all` of a fresh clone: no .venv yet and no stage folder, so there is nothing
    to check and the guard (which needs the venv's python) must not run. It did: a list of only
    spaces counted as non-empty, and make stopped before installing."""
    project = copy_project(tmp_path / "fresh")
    r = make(project, "-n", "all", "ARGS=scale=ci", "PY=/nonexistent/python", check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "could not check" not in r.stdout + r.stderr
