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
import yaml

from .stagehelp import PY_ENV, ROOT, make_cfg, one_line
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


def _guard(capsys, params, data):
    from boostnet.pipeline import dvc_guard

    rc = dvc_guard.main([str(params), str(data)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    return rc, err


@pytest.mark.parametrize(
    "text, needle",
    [
        ("", "empty"),
        ("[1, 2]\n", "a list, not a mapping"),
        (
            "a: &a [x, x, x, x, x, x, x, x, x]\n"
            + "".join(f"{c}: &{c} [{', '.join(['*' + chr(ord(c) - 1)] * 9)}]\n" for c in "bcdefghi"),
            "anchors or aliases",
        ),
        ("[" * 400 + "]" * 400 + "\n", "nested at most"),
    ],
    ids=["empty", "list", "alias bomb", "400 brackets"],
)
def test_dvc_guard_refuses_a_bad_params_yaml_in_one_line(tmp_path, capsys, text, needle):
    p = tmp_path / "params.yaml"
    p.write_text(text)
    rc, err = _guard(capsys, p, tmp_path / "data")
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: ") and needle in err[0], err


def test_dvc_guard_on_a_deeply_nested_meta_json_is_one_line(tmp_path, capsys):
    meta = tmp_path / "data" / "simulate" / "meta.json"
    meta.parent.mkdir(parents=True)
    meta.write_text('{"config_read": ' + "[" * 100_000 + "]" * 100_000 + "}")
    rc, err = _guard(capsys, ROOT / "params.yaml", tmp_path / "data")
    assert rc == 2 and len(err) == 1 and "simulate" in err[0], err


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
    env = {k: v for k, v in PY_ENV.items() if k != "PYTHONPATH"}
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
