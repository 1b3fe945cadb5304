"""boostnet.pipeline.entry: one line for a command line that does not compose, Hydra left alone
otherwise (run_checked composes only after Hydra's own composition failed)."""

import os
import sys

import pytest

from boostnet.pipeline import entry

from .stagehelp import one_line, py


@pytest.fixture
def argv(monkeypatch):
    def set_(*args):
        monkeypatch.setattr(sys, "argv", ["stage", *args])

    monkeypatch.setattr(entry, "_STATE", {"started": False, "set": False, "full_error": None})
    return set_


def test_a_composition_error_before_the_body_is_one_line_and_exit_2(argv, monkeypatch, capsys):
    argv("split.vall=0")
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    seen = []

    def main():  # as Hydra with HYDRA_FULL_ERROR=1: its composition error propagates
        seen.append(os.environ.get("HYDRA_FULL_ERROR"))
        raise RuntimeError("Hydra's own several lines")

    with pytest.raises(SystemExit) as exc:
        entry.run_checked(main)
    assert exc.value.code == 2 and seen == ["1"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: split.vall=0 is not allowed"), err
    assert "HYDRA_FULL_ERROR" not in os.environ


def test_the_body_gets_the_users_setting_back_and_its_errors_pass_through(argv, monkeypatch):
    argv("split.vall=0")  # would not compose: but the body had started, so the error is the body's
    monkeypatch.setenv("HYDRA_FULL_ERROR", "0")
    seen = []

    def main():
        entry.job_started()
        seen.append(os.environ.get("HYDRA_FULL_ERROR"))
        raise ValueError("the body's own error")

    with pytest.raises(ValueError, match="the body's own error"):
        entry.run_checked(main)
    assert seen == ["0"] and os.environ["HYDRA_FULL_ERROR"] == "0"


def test_a_failure_where_the_command_line_composes_is_hydras(argv, monkeypatch):
    argv("split.val=0.3")  # composes: a failure before the body is not the overrides' fault
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)

    def main():
        raise OSError("hydra.run.dir not writable")

    with pytest.raises(OSError, match="not writable"):
        entry.run_checked(main)
    assert "HYDRA_FULL_ERROR" not in os.environ


def test_a_multirun_is_checked_before_hydra_runs(argv, capsys):
    argv("-m", "split.vall=0,1")
    ran = []
    with pytest.raises(SystemExit) as exc:
        entry.run_checked(lambda: ran.append(1))
    assert exc.value.code == 2 and not ran
    assert "split.vall=0 is not allowed" in capsys.readouterr().err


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


def test_a_stage_run_leaves_no_hydra_folder_behind(tmp_path):
    r = py("-m", "stages.split", f"paths.data_dir={tmp_path / 'd'}", cwd=tmp_path)  # refused: no simulate/
    assert r.returncode == 2
    # No outputs/<date>/<time>/, no .hydra/, no log file: only the (empty) data folder it checked.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"] and not any((tmp_path / "d").iterdir())
