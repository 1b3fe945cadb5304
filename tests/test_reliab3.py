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


# --- 3. imported or edited results do not flip claims, and the report says what was imported -------
_BENCH = {
    "decision_cost": {  # make bench's schema (a subset): the MPC is cheaper in C, ×0.055 side by side
        "hidden": 15,
        "ann_flops": 282,
        "mpc_flops": {"1": 29},
        "mpc_c_us": {"1": 0.012},
        "ann_by_hidden": {"15": {"c": 0.215}},
        "mpc_over_ann_time_ratio_at_N1": {"C -O2 scalar": {"median": 0.055, "unit": "x"}},
    }
}


def _report(d, out):
    from boostnet.report import stage

    from .test_report import _cfg

    rep = stage.run(_cfg(d, out))
    return {c.key: c for c in rep.claims}, (out / "report.md").read_text()


@pytest.fixture(scope="module")
def forged(tmp_path_factory):
    """The fixture's test accuracy set to the paper's 97.3 % while its confusion matrix says 100 %,
    the class counts of simulate/meta.json edited, both adopted (the import step); bench.json with the
    cost figures flipped by hand and its record recomputed (a forger can), the side-by-side ratio left."""
    import json

    from boostnet.report.provenance import write_vouched_json

    from .report_fixture import record_lineage, write_fixtures

    root = tmp_path_factory.mktemp("forged")
    d = write_fixtures(root / "data")
    p = d / "train" / "br" / "metrics.json"
    m = json.loads(p.read_text())
    (tn, fp), (fn, tp) = m["confusion_matrix"]
    m["confusion_matrix"], m["test_accuracy"] = [[tn + fp, 0], [0, fn + tp]], 0.973
    artifact_io.write_json(m, p)
    sm = json.loads((d / "simulate" / "meta.json").read_text())
    sm["rows_per_class"] = {"0": sm["rows"] - 100, "1": 100}
    artifact_io.write_json(sm, d / "simulate" / "meta.json")
    record_lineage(d, ("simulate", "train"))
    out = root / "reports"
    bench = json.loads(json.dumps(_BENCH))
    bench["decision_cost"]["mpc_c_us"] = {"1": 9.0}  # "cheaper" flag flipped; ×0.055 still beside it
    write_vouched_json(bench, out / "bench.json")
    return _report(d, out)


def test_an_edited_and_adopted_accuracy_does_not_flip_the_claim(forged):
    claims, _ = forged
    c = claims["accuracy"]
    assert c.verdict != "reproduced" and "confusion matrix" in c.reason, (c.verdict, c.reason)


def test_an_edited_class_balance_is_cross_checked_against_the_samples(forged):
    claims, _ = forged
    for key in ("class_balance", "dataset_rows"):
        assert claims[key].verdict == "not measured" and "samples.parquet" in claims[key].reason


def test_every_claim_resting_on_an_imported_stage_is_marked_and_the_report_lists_them(forged):
    claims, md = forged
    assert all("rests on imported" in c.reason and "(imported)" in c.measured for c in claims.values())
    assert "train is imported" in md and "simulate is imported" in md


def test_imported_stages_follow_the_upstream_records():
    from boostnet.report.provenance import imported_stages

    metas = {
        "simulate": {"imported": True, "upstream": {}},
        "split": {"upstream": {"simulate": "x"}},
        "search": {"upstream": {"split": "x"}},
        "evaluate": {"upstream": {}},
    }
    got = imported_stages(metas)
    assert got == {"simulate": ["simulate"], "split": ["simulate"], "search": ["simulate"], "evaluate": []}


# --- 4. bench.json under lineage: written with a record, refused when edited, flag from the figures --
def test_a_cost_flag_that_contradicts_its_own_ratio_flips_nothing(forged):
    claims, _ = forged
    c = claims["computation"]
    assert c.verdict == "not measured" and "disagrees with itself" in c.reason, (c.verdict, c.reason)


def test_an_edited_bench_json_is_left_out_of_the_report(tmp_path):
    import json

    from boostnet.report.provenance import write_vouched_json

    from .report_fixture import write_fixtures

    d = write_fixtures(tmp_path / "data")
    out = tmp_path / "reports"
    write_vouched_json(_BENCH, out / "bench.json")
    bench = json.loads((out / "bench.json").read_text())
    bench["decision_cost"]["mpc_c_us"] = {"1": 9.0}  # consistent with its ratio, but edited by hand
    bench["decision_cost"]["mpc_over_ann_time_ratio_at_N1"] = {"C -O2 scalar": {"median": 42.0}}
    artifact_io.write_json(bench, out / "bench.json")
    claims, md = _report(d, out)
    c = claims["computation"]
    assert c.verdict == "not measured" and "edited" in c.reason, c.reason
    assert "bench.json left out" in md


def test_a_bench_json_without_its_record_is_not_read(tmp_path):
    from boostnet.report.provenance import meta_path, read_vouched_json, write_vouched_json

    write_vouched_json(_BENCH, tmp_path / "bench.json")
    doc, sha, why = read_vouched_json(tmp_path / "bench.json")
    assert doc == _BENCH and sha and why is None
    meta_path(tmp_path / "bench.json").unlink()
    doc, sha, why = read_vouched_json(tmp_path / "bench.json")
    assert doc is None and "no bench.meta.json" in why


# --- 5. no write or delete through links; the staleness check reads no link and no giant file -------
def _lineage_data(tmp_path):
    from .test_lineage import _cfg, _commit

    d = tmp_path / "data"
    cfg = _cfg(d)
    _commit(cfg, "split", {"train.parquet": b"A" * 10})
    _commit(cfg, "search", {"selected.json": b'{"hidden": 3}'}, reads=[("split/train.parquet", "split")])
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("not the pipeline's")
    return d, cfg, outside


def test_a_link_in_a_stage_folder_and_a_planted_journal_are_refused_before_work(tmp_path):
    from boostnet.pipeline import lineage

    d, cfg, outside = _lineage_data(tmp_path)
    (d / "split" / "alt").symlink_to(outside)
    artifact_io.write_json({"outputs": ["split/alt/keep.txt"]}, d / "split" / lineage.JOURNAL)
    with pytest.raises(ConfigError, match="without links") as e:
        lineage.StageRun(cfg, "split")
    assert "\n" not in str(e.value)
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt"]


def test_a_link_that_appears_while_a_stage_runs_is_refused_at_its_commit(tmp_path):
    from boostnet.pipeline import lineage

    d, cfg, outside = _lineage_data(tmp_path)
    with lineage.StageRun(cfg, "split") as run:
        artifact_io.write_bytes(b"B" * 10, run.out("alt") / "train.parquet")
        (d / "split" / "alt").symlink_to(outside)  # after the check before work
        artifact_io.write_json({"outputs": ["split/alt/keep.txt"]}, d / "split" / lineage.JOURNAL)
        with pytest.raises(ConfigError, match="without links"):
            run.commit()
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt"]
    assert (outside / "keep.txt").read_text() == "not the pipeline's"


def test_the_staleness_check_refuses_a_link_and_caps_the_read(tmp_path, monkeypatch):
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline import lineage

    d, cfg, outside = _lineage_data(tmp_path)
    big = outside / "big.bin"
    big.write_bytes(b"A" * 10)  # the same bytes: a followed link would pass as current
    (d / "split" / "train.parquet").unlink()
    (d / "split" / "train.parquet").symlink_to(big)
    with pytest.raises(MissingArtifactError, match="a link"):
        lineage.Inputs(d).meta("search")
    (d / "split" / "train.parquet").unlink()
    (d / "split" / "train.parquet").write_bytes(b"A" * 10)
    monkeypatch.setattr(lineage, "MAX_READ_BYTES", 5)
    with pytest.raises(MissingArtifactError, match="larger than 5 bytes"):
        lineage.Inputs(d).meta("search")


# --- 6. the SLURM tool as root: no write through links, the munge key's owner and mode, no --force -
@pytest.fixture
def slurm_tool():
    import importlib.util

    spec = importlib.util.spec_from_file_location("slurm_cluster", ROOT / "tools" / "slurm_cluster.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _layout(mod, tmp_path):
    lay = mod.Layout(tmp_path / "slurm")
    lay.munge.mkdir(parents=True)
    return lay


def test_a_planted_slurm_conf_link_is_refused_not_written_through(slurm_tool, tmp_path, monkeypatch):
    lay = _layout(slurm_tool, tmp_path)
    target = tmp_path / "etc_file"
    target.write_text("precious")
    lay.conf.symlink_to(target)
    hw = dict(CPUs=2, Boards=1, SocketsPerBoard=1, CoresPerSocket=2, ThreadsPerCore=1, RealMemory=1000)
    monkeypatch.setattr(slurm_tool, "hardware", lambda: hw)
    with pytest.raises(slurm_tool.Failure, match="symbolic link"):
        slurm_tool.write_conf(lay, 6817, 6818)
    assert target.read_text() == "precious"


def test_a_munge_key_link_to_a_missing_path_creates_nothing(slurm_tool, tmp_path):
    lay = _layout(slurm_tool, tmp_path)
    missing = tmp_path / "nowhere" / "key"
    missing.parent.mkdir()
    lay.key.symlink_to(missing)
    with pytest.raises(slurm_tool.Failure, match="symbolic link"):
        slurm_tool.write_key(lay)
    assert not missing.exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_a_world_readable_key_of_another_user_is_refused(slurm_tool, tmp_path):
    lay = _layout(slurm_tool, tmp_path)
    lay.key.write_bytes(b"k" * 64)
    os.chown(lay.key, 12345, 12345)
    lay.key.chmod(0o644)
    with pytest.raises(slurm_tool.Failure, match="owned by uid 12345 with mode 0644"):
        slurm_tool.write_key(lay)
    assert lay.key.read_bytes() == b"k" * 64


def test_a_world_readable_key_is_refused(slurm_tool, tmp_path):
    lay = _layout(slurm_tool, tmp_path)
    lay.key.write_bytes(b"k" * 64)
    lay.key.chmod(0o644)
    with pytest.raises(slurm_tool.Failure, match="mode 0644"):
        slurm_tool.write_key(lay)


def test_munged_is_started_without_force(slurm_tool, tmp_path, monkeypatch):
    lay = _layout(slurm_tool, tmp_path)
    seen = []

    def fake_run(cmd, **kw):
        seen.append(cmd)
        return subprocess.CompletedProcess(cmd, 1, "", "stop here")

    monkeypatch.setattr(slurm_tool, "tool", lambda name: name)
    monkeypatch.setattr(slurm_tool.subprocess, "run", fake_run)
    name, comm, pid, log = lay.daemons[0]
    with pytest.raises(slurm_tool.Failure):
        slurm_tool.start(lay, name, comm, pid, log)
    assert seen and seen[0][0] == "munged" and "--force" not in seen[0]


# --- 7 and 8. one line and exit 2, never a traceback; the strict loader for params.yaml -----------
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


def test_a_bus_file_of_400_nested_brackets_is_one_line(tmp_path, capsys):
    p = tmp_path / "deep.yaml"
    p.write_text("[" * 400 + "]" * 400 + "\n")
    rc = importlib.import_module("boostnet.bus").main([str(p)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and "nested at most" in err[0], err


# --- 9. silent acceptances ----------------------------------------------------------------------
def test_the_env_scores_a_nan_reward_worst_not_best():
    pytest.importorskip("gymnasium")
    from boostnet.envs.boost_env import BoostConverterEnv

    env = BoostConverterEnv(reward=lambda *a: float("nan"), duration_s=0.001)
    env.reset(seed=0)
    _, r, *_ = env.step(1)
    assert r < -1e300


def test_the_env_refuses_step_after_the_episode_ended():
    pytest.importorskip("gymnasium")
    from boostnet.envs.boost_env import BoostConverterEnv

    env = BoostConverterEnv(duration_s=0.0002)
    env.reset(seed=0)
    truncated = False
    for _ in range(1000):
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            break
    assert truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    env.step(0)  # a new episode steps again


def test_the_env_refuses_a_divergence_bound_that_makes_infinite_observation_bounds():
    pytest.importorskip("gymnasium")
    from boostnet.envs.boost_env import BoostConverterEnv

    with pytest.raises(ConfigError, match="diverge_v"):
        BoostConverterEnv(diverge_v=1e308)
    import numpy as np

    assert np.all(np.isfinite(BoostConverterEnv(diverge_v=1e9).observation_space.high))


def test_compiled_folders_of_killed_runs_are_cleaned_at_the_next_build(tmp_path):
    from boostnet.controllers import mpc_long_c

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f"{mpc_long_c.PREFIX}{dead.pid}-abc"
    live = tmp_path / f"{mpc_long_c.PREFIX}{os.getpid()}-abc"
    for d in (stale, live):
        d.mkdir()
        (d / "mpc_long.so").write_bytes(b"x")
    other = tmp_path / "unrelated"
    other.mkdir()
    assert mpc_long_c.clean_stale(str(tmp_path)) == [str(stale)]
    assert not stale.exists() and live.exists() and other.exists()


# --- 11. the fuzz budget counts the work, not the machine's load; make test says what it skipped --
def test_the_fuzz_budget_stops_a_busy_loop_by_its_cpu_time_and_ignores_waiting():
    import time

    from .test_fuzz_inputs import Hang, time_budget

    with pytest.raises(Hang), time_budget(0.2):
        while True:
            pass
    with time_budget(0.2):
        time.sleep(0.4)  # waiting (a loaded machine) uses no CPU time: within the budget


# --- 11. tests that kill the mutants that survived (tools/mutate.py: the issue30-* mutants) -----
def test_a_blocking_list_as_long_as_the_horizon_is_accepted():
    from boostnet.pipeline import settings

    from .stagehelp import make_cfg

    st = settings.load(make_cfg("expert=mpc_long", "expert.horizon=3", "expert.blocking=[1,5,25]"))
    assert list(st.expert.blocking) == [1, 5, 25]
    with pytest.raises(ConfigError, match="expert.blocking"):
        settings.load(make_cfg("expert=mpc_long", "expert.horizon=3", "expert.blocking=[1,5,25,25]"))


def test_the_disconnect_claim_is_not_reproduced_when_the_ann_diverges_on_its_scenario(tmp_path):
    from .test_report_claims import ANN, load_artifacts, set_metric, verdict, write_fixtures

    art = load_artifacts(write_fixtures(tmp_path / "d"), tmp_path / "r", ("br", "mlp"))
    assert verdict(art, "disconnect") == "reproduced"
    set_metric(art, ANN, "paper_load_disconnect", "diverged", 1.0, segment=2)  # a later segment
    assert verdict(art, "disconnect") == "not reproduced"


def test_the_blocked_split_sizes_validation_by_its_own_fraction():
    from boostnet.learning.split import split_indices

    parts = split_indices(100, {"train": 0.5, "val": 0.3, "test": 0.2}, seed=0, method="blocked")
    assert [len(parts[k]) for k in ("train", "val", "test")] == [50, 30, 20]
    assert parts["val"][0] == 50 and parts["test"][0] == 80  # contiguous blocks in time order


def test_a_swept_paths_group_gives_each_job_its_own_folders():
    from omegaconf import OmegaConf

    from boostnet.pipeline.callbacks import shared_folders

    cfg = {
        "paths": {"data_dir": "data", "reports_dir": "reports"},
        "hydra": {"overrides": {"task": ["paths=default,sweep"]}},
    }
    assert shared_folders(OmegaConf.create(cfg)) == []


def test_deploy_does_not_pass_when_the_per_call_entry_points_disagree_with_the_batch(tmp_path, monkeypatch):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    import numpy as np

    from boostnet.export import deploy, synthetic
    from boostnet.export.c_export import find_compiler
    from boostnet.export.ctypes_controller import CompiledANN

    if find_compiler(None) is None:
        pytest.skip("no C compiler")
    net = synthetic.law_network(4, seed=1)
    feats = ["vref_v", "vc_v", "il_a"]
    deploy.write_export(net, feats, tmp_path, model="br", onnx=True)
    X = synthetic.uniform_samples(200, seed=2)[feats].to_numpy()
    assert deploy.verify(net, feats, tmp_path, X)["passed"]
    real = CompiledANN.decide
    monkeypatch.setattr(CompiledANN, "decide", lambda self, *row: 1 - real(self, *row))  # per call wrong
    ver = deploy.verify(net, feats, tmp_path, X)
    assert ver["checks"]["c_float64"]["per_call_equals_batch"] is False and ver["passed"] is False
    assert np.isfinite(X).all()


def test_timing_fields_inside_lists_are_masked_from_the_lineage_hash():
    import json

    from boostnet.pipeline.lineage import content_sha256

    a = json.dumps({"fits": [{"seed": 0, "fit_time_s": 1.0}]}).encode()
    b = json.dumps({"fits": [{"seed": 0, "fit_time_s": 2.5}]}).encode()
    c = json.dumps({"fits": [{"seed": 1, "fit_time_s": 1.0}]}).encode()
    assert content_sha256("x.json", a) == content_sha256("x.json", b) != content_sha256("x.json", c)


def test_the_long_expert_decides_after_a_load_step_as_a_fresh_controller_does():
    import numpy as np

    from boostnet.controllers import LongHorizonMPC

    from .test_mpc_long import context, random_states

    v, i, vref, vin, g = random_states(300, seed=5)
    ctx = context(0.1, g.copy(), vin)
    kw = dict(horizon=4, blocking=[1, 5], w_v=1.0, w_i=0.05, w_sw=0.0, i_limit_a=40.0)
    ctrl = LongHorizonMPC(**kw)
    ctrl.reset(ctx)
    ctrl.decide(v, i, vref, ctx)  # its block maps built for the first load
    g2 = np.where(np.isfinite(1 / np.where(g > 0, g, np.nan)), g * 4.0, 1 / 5.0)  # every load steps
    ctx.g_s[:] = g2  # as the simulator does at a load step: g in place, the one-period maps updated
    ctx.maps.update(np.arange(g2.size), ctx.model, ctx.g_s, ctx.t_s)
    after = ctrl.decide(v, i, vref, ctx)
    fresh_ctx = context(0.1, g2.copy(), vin)
    fresh = LongHorizonMPC(**kw)
    fresh.reset(fresh_ctx)
    want = fresh.decide(v, i, vref, fresh_ctx)
    assert np.array_equal(after, want)


# --- 10. config lineage key by key: what DAgger's networks depend on, not whole sections ----------
_EVAL = {
    "band": 0.02,
    "steady_window_s": 0.01,
    "scenarios": ["heldout_vref85"],
    "controllers": ["mpc", "dagger"],
}


def _dagger_data(tmp_path, old_style=False):
    import json

    from boostnet.pipeline import lineage

    from .test_lineage import _cfg, _commit

    d = tmp_path / "data"
    _commit(_cfg(d, evaluate=dict(_EVAL)), "dagger", {"rounds.parquet": b"R"})
    if old_style:  # a meta written before: the evaluate section recorded whole
        p = d / "dagger" / "meta.json"
        meta = json.loads(p.read_text())
        meta["config_read"]["evaluate"] = dict(_EVAL)
        meta["meta_sha256"] = lineage.meta_digest(meta)
        artifact_io.write_json(meta, p)
    return d


@pytest.mark.parametrize("old_style", [False, True], ids=["new meta", "meta recorded whole"])
def test_evaluating_the_dagger_network_on_a_user_scenario_with_some_controllers_needs_no_rerun(
    tmp_path, old_style
):
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline.lineage import Inputs, stage_config

    from .test_lineage import _cfg

    d = _dagger_data(tmp_path, old_style)
    mine = dict(_EVAL, scenarios=[str(tmp_path / "my_scenario.yaml")], controllers=["dagger"])
    reader = Inputs(d, "evaluate", stage_config(_cfg(d, evaluate=mine), "evaluate"))
    assert reader.read("dagger/rounds.parquet", "dagger") == b"R"
    # a key DAgger's networks do depend on is still refused
    other = Inputs(d, "evaluate", stage_config(_cfg(d, evaluate=dict(mine, band=0.05)), "evaluate"))
    with pytest.raises(MissingArtifactError, match="evaluate.band"):
        other.read("dagger/rounds.parquet", "dagger")


def test_the_dagger_meta_records_only_the_evaluate_keys_it_depends_on(tmp_path):
    import json

    d = _dagger_data(tmp_path)
    made = json.loads((d / "dagger" / "meta.json").read_text())["config_read"]
    assert made["evaluate"] == {"band": 0.02, "steady_window_s": 0.01}


def test_the_general_network_evaluated_on_a_user_scenario_with_some_controllers_end_to_end(tmp_path):
    """A tiny DAgger round, then the evaluate stage on the user's own scenario file with a subset of
    the controllers: no re-run of dagger asked for; a changed evaluate.band still is."""
    import pandas as pd

    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline import dagger as dstage
    from boostnet.pipeline import evaluate as estage
    from boostnet.pipeline import simulate as sstage
    from boostnet.pipeline import split as pstage

    from .test_general import cfg_with

    held = tmp_path / "held.yaml"
    held.write_text(
        "name: tiny_heldout\nduration_s: 0.03\nvref_v: [[0.0, 100.0]]\nload_ohm: [[0.0, 20.0]]\nvin_v: [[0.0, 70.0]]\n"
    )
    mine = tmp_path / "my_scenario.yaml"
    mine.write_text("name: my_scenario\nduration_s: 0.02\nvref_v: [[0.0, 90.0]]\nload_ohm: [[0.0, 30.0]]\n")
    base = [
        "dataset=general",
        f"paths.data_dir={tmp_path / 'data'}",
        f"paths.reports_dir={tmp_path / 'reports'}",
        "simulate.progress=false",
        "dataset.episodes=2",
        "dataset.duration_s=0.02",
        "dataset.stride=4",
        "dagger.rounds=0",
        "dagger.episodes=1",
        "dagger.eval_episodes=1",
        "dagger.replicates=1",
        "dagger.eval_overrides={duration_s: 0.02, vref_levels: 1, load_levels: 1}",
        "dagger.hidden=2",
        "dagger.epochs=2",
        "dagger.n_jobs=1",
        "dagger.progress=false",
        "dagger.ablation=[]",
        f"dagger.heldout=[{held}]",
        "dagger.baseline_network=null",
        "evaluate.progress=false",
        "evaluate.literal_check=false",
    ]
    cfg = cfg_with(*base)
    for stage in (sstage, pstage, dstage):
        stage.run(cfg)
    estage.run(cfg_with(*base, f"evaluate.scenarios=[{mine}]", "evaluate.controllers=[mpc,ann_br]"))
    m = pd.read_parquet(tmp_path / "data" / "evaluate" / "metrics.parquet")
    assert set(m["scenario"]) == {"my_scenario"} and set(m["controller"]) == {"mpc", "ann_br"}
    with pytest.raises(MissingArtifactError, match="evaluate.band"):
        estage.run(cfg_with(*base, f"evaluate.scenarios=[{mine}]", "evaluate.band=0.05"))
