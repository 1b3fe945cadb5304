"""DVC end to end: `dvc repro` of the whole graph, then nothing, then only the stage whose parameter
changed. Its own file (it was in test_engines.py) so that the suite's workers can run it beside the
ci `make all` of test_engines.py instead of after it."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .test_engines import CI, DVC_SMALL, ENV, STAGES, copy_project


def test_dvc_repro_then_nothing_then_only_the_changed_stage(tmp_path):
    dvc = shutil.which("dvc", path=str(Path(sys.executable).parent)) or shutil.which("dvc")
    if dvc is None:
        pytest.skip("dvc is not installed (pip install -e '.[dvc]')")
    project = copy_project(tmp_path / "project")
    env = dict(ENV, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    params = subprocess.run(
        # one evaluate scenario: dvc's bookkeeping does not need three (a faster suite)
        [
            sys.executable,
            "-m",
            "stages.simulate",
            "--cfg",
            "job",
            "--resolve",
            *CI,
            *DVC_SMALL,
        ],
        cwd=project,
        capture_output=True,
        text=True,
        check=True,
        env=env,
    ).stdout
    (project / "params.yaml").write_text(params)

    def run(*args, check=True):
        r = subprocess.run(
            [dvc, *args], cwd=project, capture_output=True, text=True, timeout=600, env=env, check=False
        )
        assert not check or r.returncode == 0, f"dvc {' '.join(args)}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        return r.stdout

    run("init", "--no-scm", "-q")
    first = run("repro")
    for s in STAGES:
        assert f"Running stage '{s}'" in first, s
    assert (project / "reports" / "metrics.json").is_file() and (project / "dvc.lock").is_file()
    second = run("repro")
    assert "Running stage" not in second and "up to date" in second, second
    # One parameter: only the stage that reads it is out of date.
    (project / "params.yaml").write_text(params.replace("duty: 0.3\n", "duty: 0.35\n", 1))
    status = run("status", "--json")
    assert list(json.loads(status)) == ["evaluate"], status
