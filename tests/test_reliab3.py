"""Reliability, third round (issue 30): never clobber what is not ours, adopt only whole folders,
show what was imported, and the cases a hostile pass found. Each test fails on the code before."""

from __future__ import annotations

import importlib
import os
import stat
import subprocess
import sys

import pytest

from boostnet import artifact_io
from boostnet.errors import ConfigError

from .stagehelp import ROOT


def _fifo(tmp_path, name="pipe"):
    p = tmp_path / name
    os.mkfifo(p)
    return p


def _still_fifo(p) -> bool:
    return stat.S_ISFIFO(os.lstat(p).st_mode)


# --- 1. --out never replaces a device node or a FIFO ----------------------------------------------
def test_atomic_write_refuses_a_fifo_and_leaves_it(tmp_path):
    p = _fifo(tmp_path)
    with pytest.raises(ConfigError, match="not a regular file|regular file or a new path"):
        artifact_io.write_bytes(b"x", p)
    assert _still_fifo(p) and [q.name for q in tmp_path.iterdir()] == ["pipe"]  # no temporary left


@pytest.mark.parametrize(
    "module, args", [("boostnet.try", ["paper_normal", "mpc", "scale=ci"]), ("boostnet.bus", ["bus_share"])]
)
def test_try_and_bus_out_onto_a_fifo_is_one_line_exit_2(tmp_path, capsys, module, args):
    p = _fifo(tmp_path)
    rc = importlib.import_module(module).main([*args, "--out", str(p)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: --out=") and "regular file" in err[0]
    assert _still_fifo(p)


def test_collect_refuses_a_fifo_in_its_out_folder_before_writing(tmp_path):
    from boostnet.report import collect

    out = tmp_path / "out"
    out.mkdir()
    p = _fifo(out, "summary.md")
    with pytest.raises(ConfigError, match="out="):
        collect.run({"sweep_dir": str(tmp_path / "nosweep"), "out": str(out), "dpi": 50})
    assert _still_fifo(p) and sorted(q.name for q in out.iterdir()) == ["summary.md"]


def test_the_report_refuses_a_fifo_among_its_files_before_writing(tmp_path):
    from types import SimpleNamespace

    from boostnet.report.output import write_report

    p = _fifo(tmp_path, "report.html")
    rep = SimpleNamespace(figures={}, markdown="m", html="h", metrics={}, claims=[], warnings=[])
    with pytest.raises(ConfigError, match="paths.reports_dir"):
        write_report(rep, tmp_path)
    assert _still_fifo(p) and sorted(q.name for q in tmp_path.iterdir()) == ["report.html"]


def _notebook(*args, cwd):
    return subprocess.run(
        [sys.executable, str(ROOT / "tools" / "run_notebook.py"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_notebook_runner_refuses_a_fifo_a_missing_and_a_non_json_notebook(tmp_path):
    p = _fifo(tmp_path)
    (tmp_path / "bad.ipynb").write_text("{")
    for args in (
        ["missing.ipynb"],
        ["bad.ipynb"],
        [str(ROOT / "examples" / "quickstart.ipynb"), "--out", str(p)],
    ):
        r = _notebook(*args, cwd=tmp_path)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), (args, r.stderr)
        assert "\x1b[" not in r.stderr
    assert _still_fifo(p)


def test_an_out_path_with_a_line_break_is_reported_on_one_line(tmp_path, capsys):
    bad = tmp_path / "no\nsuch" / "x.png"
    (tmp_path / "no\nsuch").write_text("a file, so the folder cannot be made")
    rc = importlib.import_module("boostnet.try").main(["paper_normal", "mpc", "scale=ci", "--out", str(bad)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: "), err


# --- 2. a torn commit is never adopted, and the reader's line says re-run -------------------------
def _torn_split(tmp_path, monkeypatch, kill_staging=False):
    from boostnet.pipeline import lineage

    from .test_lineage import _cfg, _commit

    d = tmp_path / "data"
    cfg = _cfg(d)
    _commit(cfg, "split", {"train.parquet": b"A" * 10, "test.parquet": b"B" * 10})
    real, calls = os.replace, []

    def dies(a, b):
        if os.path.dirname(b) == str(d / "split") and not str(b).endswith(lineage.JOURNAL):
            calls.append(b)
            if len(calls) == 2:  # one file of the new run moved in, the other still the old one's
                raise KeyboardInterrupt
        return real(a, b)

    monkeypatch.setattr(lineage.os, "replace", dies)
    monkeypatch.setattr(lineage.StageRun, "discard", lambda self: None)  # kill -9: nothing cleans up
    with pytest.raises(KeyboardInterrupt):
        _commit(cfg, "split", {"train.parquet": b"C" * 10, "test.parquet": b"D" * 10})
    monkeypatch.undo()
    return d


def test_a_torn_commit_is_refused_by_adopt_and_the_reader_says_re_run(tmp_path, monkeypatch, capsys):
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline import lineage

    d = _torn_split(tmp_path, monkeypatch)
    assert (d / "split" / lineage.JOURNAL).exists() and not (d / "split" / "meta.json").exists()
    with pytest.raises(MissingArtifactError) as e:
        lineage.Inputs(d).read("split/train.parquet", "split")
    assert "re-run 'split'" in str(e.value) and "lineage adopt" not in str(e.value)
    assert lineage.main(["adopt", "split", "--data-dir", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "torn" in err[0] and "re-run 'split'" in err[0]
    assert not (d / "split" / "meta.json").exists()


def test_adopt_refuses_a_stage_with_staging_left_over(tmp_path, monkeypatch):
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline import lineage

    d = _torn_split(tmp_path, monkeypatch)
    (d / "split" / lineage.JOURNAL).unlink()  # only the staging of the killed run is left
    assert list((d / lineage.STAGING).glob("split.*"))
    with pytest.raises(MissingArtifactError, match="not whole"):
        lineage.adopt(d, "split")
    assert not (d / "split" / "meta.json").exists()
