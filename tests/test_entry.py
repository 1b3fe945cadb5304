"""boostnet.pipeline.entry: one line for a command line that does not compose, Hydra left alone
otherwise (run_checked composes only after Hydra's own composition failed)."""

import os
import sys

import pytest

from boostnet.pipeline import entry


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
