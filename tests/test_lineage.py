"""Lineage (boostnet.pipeline.lineage): it vouches only for what a stage read, byte for byte.

The stage-level mechanism is tested with the real StageRun on small files; the report's reads on
the report fixture; the stages' own use by the pipeline tests (test_learning_stages, test_hardening).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pandas as pd
import pytest
from omegaconf import OmegaConf

from boostnet import artifact_io
from boostnet.errors import ConfigError, MissingArtifactError
from boostnet.pipeline import lineage
from boostnet.pipeline.lineage import Inputs, StageRun, adopt, content_sha256

from .conftest import ROOT
from .report_fixture import record_lineage, write_fixtures
from .stagehelp import one_line, run_stage


def _cfg(data, **sections):
    base = {"paths": {"data_dir": str(data), "reports_dir": str(data.parent / "reports")}, "seed": 0}
    base.update({"train": {"restarts": 1}, "search": {"n_jobs": 1, "hidden": [2]}, "split": {"train": 0.6}})
    base.update(sections)
    return OmegaConf.create(base)


def _commit(cfg, stage, files: dict, reads=(), meta=None, fail_after_write=False):
    """A stage run that reads ``reads`` ((rel, producer) pairs) and writes ``files`` {name: bytes}."""
    with StageRun(cfg, stage) as run:
        for rel, producer in reads:
            run.read(rel, producer)
        for name, data in files.items():
            artifact_io.write_bytes(data, run.out() / name)
        if fail_after_write:
            raise RuntimeError("the stage failed after its first output")
        return run.commit(meta)


@pytest.fixture
def data(tmp_path):
    d = tmp_path / "data"
    cfg = _cfg(d)
    _commit(cfg, "split", {"train.parquet": b"A" * 10})
    _commit(cfg, "search", {"selected.json": b'{"hidden": 3}'}, reads=[("split/train.parquet", "split")])
    return d, cfg


def test_a_file_rewritten_while_a_stage_runs_is_recorded_as_used_then_refused_downstream(data):
    """train re-runs (other weights) while evaluate runs: evaluate records the weights it read, and
    the report refuses evaluate as stale instead of vouching for metrics of other weights."""
    d, cfg = data
    _commit(cfg, "train", {"br/weights.npz": b"old weights"})
    with StageRun(cfg, "evaluate") as ev:
        used = ev.read("train/br/weights.npz", "train")
        _commit(cfg, "train", {"br/weights.npz": b"new weights"})  # the concurrent run lands
        artifact_io.write_bytes(b"metrics of " + used, ev.out() / "metrics.parquet")
        rec = ev.commit()
    assert rec["inputs"]["train/br/weights.npz"] == content_sha256("x", b"old weights")
    with pytest.raises(MissingArtifactError, match=r"stale \(train/br/weights.npz changed"):
        Inputs(d).read("evaluate/metrics.parquet", "evaluate")


def test_a_producer_rewritten_between_two_reads_is_refused(data):
    d, cfg = data
    _commit(cfg, "train", {"br/weights.npz": b"w1", "br/model.json": b"{}"})
    reader = Inputs(d)
    reader.read("train/br/weights.npz", "train")
    _commit(cfg, "train", {"br/weights.npz": b"w2", "br/model.json": b'{"x": 1}'})
    with pytest.raises(MissingArtifactError, match="modified since"):
        reader.read("train/br/model.json", "train")  # not a mix of two runs


def test_missing_or_emptied_meta_is_an_error_not_a_pass(data):
    d, cfg = data
    (d / "split" / "meta.json").write_text("")
    with pytest.raises(MissingArtifactError, match="not valid JSON"):
        Inputs(d).read("split/train.parquet", "split")
    (d / "split" / "meta.json").unlink()
    with pytest.raises(MissingArtifactError, match="nothing vouches") as err:
        Inputs(d).read("split/train.parquet", "split")
    assert "lineage adopt split" in str(err.value) and err.value.stage == "split"


@pytest.mark.parametrize(
    "edit,why",
    [
        (lambda m: [], "a JSON list"),
        (lambda m: "NaN", "a JSON float, expected an object"),
        (lambda m: "[" * 100_000 + "]" * 100_000, "not valid JSON"),  # deep nesting
        (lambda m: {**m, "rows": 12345}, "does not match its meta_sha256"),  # a hand edit
        (lambda m: {**m, "stage": "train"}, "'stage' is 'train'"),
    ],
)
def test_a_malformed_meta_is_one_clear_error(data, edit, why):
    d, _ = data
    p = d / "split" / "meta.json"
    new = edit(json.loads(p.read_text()))
    p.write_text(new if isinstance(new, str) else json.dumps(new))
    with pytest.raises(MissingArtifactError, match=why) as err:
        Inputs(d).read("split/train.parquet", "split")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("rel", ["../../etc/passwd", "/etc/passwd", "split/../../x", "split/a\\b"])
def test_a_meta_naming_a_file_outside_the_data_folder_is_refused_unread(data, rel):
    d, _ = data
    p = d / "search" / "meta.json"
    m = json.loads(p.read_text())
    m["inputs"][rel] = "0" * 64
    m["meta_sha256"] = lineage.meta_digest(m)  # a consistent record: the path itself must be refused
    p.write_text(json.dumps(m))
    with pytest.raises(MissingArtifactError, match="not a path inside the data folder"):
        Inputs(d).read("search/selected.json", "search")


def test_links_out_of_the_data_folder_and_loops_are_refused(data, tmp_path):
    d, cfg = data
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "train.parquet").write_bytes(b"A" * 10)
    (d / "split" / "train.parquet").unlink()
    (d / "split" / "train.parquet").symlink_to(outside / "train.parquet")
    with pytest.raises(MissingArtifactError, match="link out of the data folder"):
        Inputs(d).read("split/train.parquet", "split")
    (d / "split" / "train.parquet").unlink()
    (d / "split" / "train.parquet").symlink_to(d / "split" / "train.parquet")  # a loop
    with pytest.raises(MissingArtifactError, match="unreadable"):
        Inputs(d).read("split/train.parquet", "split")


def test_a_file_the_producer_did_not_record_is_not_read(data):
    d, _ = data
    (d / "split" / "extra.parquet").write_bytes(b"planted")
    with pytest.raises(MissingArtifactError, match="not among the outputs"):
        Inputs(d).read("split/extra.parquet", "split")


def test_config_lineage_refuses_an_upstream_made_with_other_values(data):
    d, cfg = data
    seed = _cfg(d, seed=1)
    with pytest.raises(MissingArtifactError, match=r"seed=0.*seed=1 \(both stages read 'seed'\)"):
        StageRun(seed, "search").read("split/train.parquet", "split")
    # worker counts and progress bars change no result: not a mismatch
    train = _cfg(d, search={"n_jobs": 2, "hidden": [2], "progress": True})
    StageRun(train, "train").read("search/selected.json", "search")
    with pytest.raises(MissingArtifactError, match="search.hidden"):
        StageRun(_cfg(d, search={"n_jobs": 1, "hidden": [5]}), "train").read("search/selected.json", "search")


def test_a_stage_that_fails_after_its_first_output_leaves_the_folder_as_it_was(data):
    d, cfg = data
    before = {p.name: p.read_bytes() for p in (d / "split").iterdir()}
    with pytest.raises(RuntimeError):
        _commit(cfg, "split", {"train.parquet": b"B" * 10}, fail_after_write=True)
    assert {p.name: p.read_bytes() for p in (d / "split").iterdir()} == before
    assert not list((d / lineage.STAGING).iterdir())  # no staging left behind
    Inputs(d).read("split/train.parquet", "split")  # still vouched for


def test_a_commit_killed_midway_leaves_nothing_vouched(data, monkeypatch):
    """The old meta.json goes first and the new one last: a half-moved set has no record."""
    d, cfg = data
    real, calls = os.replace, []

    def dies_on_second(a, b):
        if os.path.dirname(b) == str(d / "split"):  # moves into place (not the staged writes)
            calls.append(b)
            if len(calls) == 2:  # the first output is in place, the next move dies
                raise KeyboardInterrupt
        return real(a, b)

    monkeypatch.setattr(lineage.os, "replace", dies_on_second)
    with pytest.raises(KeyboardInterrupt):
        _commit(cfg, "split", {"train.parquet": b"C" * 10, "val.parquet": b"D" * 10})
    monkeypatch.setattr(lineage.os, "replace", real)
    assert not (d / "split" / "meta.json").exists()
    with pytest.raises(MissingArtifactError, match="nothing vouches"):
        Inputs(d).read("split/train.parquet", "split")


def test_outputs_of_the_previous_run_that_this_run_did_not_make_are_removed(data):
    d, cfg = data
    _commit(cfg, "evaluate", {"metrics.parquet": b"m", "paper_literal.json": b"{}"})
    _commit(cfg, "evaluate", {"metrics.parquet": b"m2"})
    assert not (d / "evaluate" / "paper_literal.json").exists()
    assert not Inputs(d).has("evaluate/paper_literal.json", "evaluate")


def test_timing_fields_are_masked_and_every_other_edit_changes_the_hash():
    a = artifact_io.dumps_json({"test_accuracy": 0.99, "fit_time_s": 1.5}).encode()
    b = artifact_io.dumps_json({"test_accuracy": 0.99, "fit_time_s": 7.25}).encode()
    c = artifact_io.dumps_json({"test_accuracy": 0.98, "fit_time_s": 1.5}).encode()
    assert content_sha256("m.json", a) == content_sha256("m.json", b) != content_sha256("m.json", c)

    def pq(acc, t):
        import io

        buf = io.BytesIO()
        pd.DataFrame({"val_accuracy": [acc], "fit_time_s": [t]}).to_parquet(buf)
        return buf.getvalue()

    assert content_sha256("r.parquet", pq(0.9, 1.0)) == content_sha256("r.parquet", pq(0.9, 2.0))
    assert content_sha256("r.parquet", pq(0.9, 1.0)) != content_sha256("r.parquet", pq(0.8, 1.0))
    plain = b'{"hidden": 3}'  # no timing field: the plain sha256 of the bytes
    assert content_sha256("s.json", plain) == artifact_io.hashlib.sha256(plain).hexdigest()


def test_every_file_the_report_reads_is_checked(tmp_path):
    """Edits to files the report used to read unchecked (metrics.json, results.parquet,
    paper_literal.json, the contents of simulate/meta.json) are refused."""
    from boostnet.report.artifacts import load_artifacts

    d = write_fixtures(tmp_path / "arts")
    load_artifacts(d, tmp_path / "r")  # as written: accepted

    def edited(rel, change):
        e = tmp_path / f"e{abs(hash(rel))}"
        shutil.copytree(d, e)
        p = e / rel
        if rel.endswith(".parquet"):
            df = pd.read_parquet(p)
            change(df)
            df.to_parquet(p)
        else:
            obj = json.loads(p.read_text())
            change(obj)
            p.write_text(json.dumps(obj))
        return e

    cases = {
        "train/br/metrics.json": lambda m: m.update(test_accuracy=0.5),
        "evaluate/paper_literal.json": lambda m: m.update(boosted=True),
        "search/results.parquet": lambda df: df.loc[0, "val_accuracy"].__class__,  # rewritten as is
        "simulate/meta.json": lambda m: m.update(rows=7),
    }
    cases["search/results.parquet"] = lambda df: df.__setitem__("val_accuracy", df["val_accuracy"] - 0.1)
    for rel, change in cases.items():
        e = edited(rel, change)
        with pytest.raises(MissingArtifactError, match="modified since|does not match its meta_sha256"):
            load_artifacts(e, tmp_path / "r")


def _adopt_cli(*args):
    """``python -m boostnet.pipeline.lineage adopt ARGS`` as a user runs it."""
    cmd = [sys.executable, "-m", "boostnet.pipeline.lineage", "adopt", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)


def test_the_import_step_records_files_made_elsewhere(tmp_path):
    d = tmp_path / "data"
    (d / "train" / "br").mkdir(parents=True)
    (d / "train" / "br" / "weights.npz").write_bytes(b"w")
    with pytest.raises(MissingArtifactError, match="nothing vouches"):
        Inputs(d).read("train/br/weights.npz", "train")
    r = _adopt_cli("train", "--data-dir", str(d), "--source", "lab")
    assert r.returncode == 0, r.stderr
    meta = json.loads((d / "train" / "meta.json").read_text())
    assert meta["imported"] is True and meta["source"] == "lab" and meta["config_read"] is None
    assert Inputs(d).read("train/br/weights.npz", "train") == b"w"
    r = _adopt_cli("train", "--data-dir", str(tmp_path / "none"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is missing" in r.stderr


def test_a_recorded_fixture_can_be_edited_only_through_the_record(tmp_path):
    d = write_fixtures(tmp_path / "arts")
    p = d / "search" / "selected.json"
    p.write_text(json.dumps({"hidden": 15}))
    with pytest.raises(MissingArtifactError):
        Inputs(d).json("search/selected.json", "search")
    record_lineage(d, ("search",))
    assert Inputs(d).json("search/selected.json", "search")["hidden"] == 15


def test_train_rerun_during_the_real_evaluate_stage_is_recorded_and_the_report_refuses(tmp_path, monkeypatch):
    """The issue's case with the real stages: evaluate records the weights it ran (not the ones
    on disk when it wrote its meta.json), and the report refuses the now stale evaluation."""
    from boostnet import network
    from boostnet.pipeline import evaluate as ev_stage
    from boostnet.report import stage as report_stage

    from .stagehelp import make_cfg

    d = write_fixtures(tmp_path / "data")
    old_sha = artifact_io.file_sha256(d / "train" / "br" / "weights.npz")
    sc = tmp_path / "short.yaml"
    sc.write_text(
        json.dumps({"name": "short", "duration_s": 0.01, "vref_v": [[0.0, 95.0]], "load_ohm": [[0.0, 20.0]]})
    )
    real, landed = ev_stage.simulate, []

    def simulate_while_train_reruns(*a, **k):
        if not landed:  # another train run lands after evaluate read its inputs
            arrays, meta = network.load_network(d / "train" / "br")
            network.save_network(d / "train" / "br", dict(arrays, W2=-arrays["W2"]), meta)
            record_lineage(d, ("train",))
            landed.append(1)
        return real(*a, **k)

    monkeypatch.setattr(ev_stage, "simulate", simulate_while_train_reruns)
    args = [f"paths.data_dir={d}", f"paths.reports_dir={tmp_path / 'reports'}"]
    ev_stage.run(make_cfg(*args, "evaluate.controllers=[ann_br]", f"evaluate.scenarios=[{sc}]"))
    meta = json.loads((d / "evaluate" / "meta.json").read_text())
    assert landed and meta["inputs"]["train/br/weights.npz"] == old_sha  # what was used
    assert artifact_io.file_sha256(d / "train" / "br" / "weights.npz") != old_sha
    with pytest.raises(MissingArtifactError, match=r"evaluate is stale \(train/br/weights.npz changed"):
        report_stage.run(make_cfg(*args))


@pytest.mark.parametrize("kind", ["out", "loop", "file"])
def test_a_stage_folder_that_links_out_or_loops_is_refused_before_work(tmp_path, kind):
    from boostnet.errors import ConfigError

    d = tmp_path / "data"
    d.mkdir()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    target = {"out": outside, "loop": d / "split", "file": None}[kind]
    if target is None:
        (d / "split").write_text("a file where the stage folder goes")
    else:
        (d / "split").symlink_to(target)
    with pytest.raises(ConfigError, match="paths.data_dir") as err:
        StageRun(_cfg(d), "split")
    assert "\n" not in str(err.value)
    assert list(outside.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# found by the hostile pass
# ---------------------------------------------------------------------------------------------
def test_make_targets_are_the_meta_written_last_so_a_killed_commit_is_re_run():
    from boostnet.pipeline.graph import STAGES

    for s in STAGES.values():
        if s.target.startswith("data:"):
            assert s.target == f"data:{s.name}/meta.json", s.name


def test_a_commit_killed_midway_is_cleaned_up_by_the_next(data, monkeypatch):
    """The journal (.commit.json) lists what a commit replaces, so outputs a killed commit moved in
    are removed by the next commit that does not make them."""
    d, cfg = data
    real, calls = os.replace, []

    def dies(a, b):
        if os.path.dirname(b) == str(d / "split") and not str(b).endswith(".commit.json"):
            calls.append(b)
            if len(calls) == 2:
                raise KeyboardInterrupt
        return real(a, b)

    monkeypatch.setattr(lineage.os, "replace", dies)
    with pytest.raises(KeyboardInterrupt):
        _commit(cfg, "split", {"extra.parquet": b"E", "train.parquet": b"F" * 10})
    monkeypatch.setattr(lineage.os, "replace", real)
    assert (d / "split" / "extra.parquet").exists() and (d / "split" / lineage.JOURNAL).exists()
    _commit(cfg, "split", {"train.parquet": b"G" * 10})
    assert not (d / "split" / "extra.parquet").exists() and not (d / "split" / lineage.JOURNAL).exists()
    assert Inputs(d).read("split/train.parquet", "split") == b"G" * 10


def test_a_commit_never_runs_unlocked_and_staging_must_be_a_plain_folder(data, tmp_path):
    from boostnet.errors import ConfigError

    d, cfg = data
    (d / lineage.LOCK).unlink()
    (d / lineage.LOCK).mkdir()  # the lock cannot be opened
    with pytest.raises(OSError):
        _commit(cfg, "split", {"train.parquet": b"H"})
    (d / lineage.LOCK).rmdir()
    shutil.rmtree(d / lineage.STAGING, ignore_errors=True)
    (tmp_path / "out").mkdir()
    (d / lineage.STAGING).symlink_to(tmp_path / "out")
    with pytest.raises(ConfigError, match="staging"):
        _commit(cfg, "split", {"train.parquet": b"H"})


def test_adopt_refuses_links_and_odd_names_in_one_line(tmp_path):
    d = tmp_path / "data"
    (tmp_path / "ext").mkdir()
    d.mkdir()
    (d / "train").symlink_to(tmp_path / "ext")
    with pytest.raises(MissingArtifactError, match="link out of the data folder"):
        adopt(d, "train")
    assert not (tmp_path / "ext" / "meta.json").exists()
    (d / "train").unlink()
    (d / "train").mkdir()
    (d / "train" / "a\nerror: forged").write_text("x")
    with pytest.raises(MissingArtifactError) as err:
        adopt(d, "train")
    assert "\n" not in str(err.value) and "not a plain path" in str(err.value)
    r = _adopt_cli("nope", "--data-dir", str(d))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a stage" in r.stderr


def test_collect_refuses_a_job_whose_artifacts_were_made_with_other_settings(data):
    """A job folder holding another job's search (made with search.hidden=[2]) under overrides
    that say [5] is refused, not filed under the wrong overrides; a broken overrides.yaml is one line."""
    from boostnet.errors import ConfigError
    from boostnet.report.sweep import _job_overrides, _job_rows

    d, cfg = data
    job = d.parent / "job"
    (job / ".hydra").mkdir(parents=True)
    shutil.copytree(d, job / "data")
    (job / ".hydra" / "config.yaml").write_text(
        OmegaConf.to_yaml(_cfg(d, search={"n_jobs": 1, "hidden": [2]}))
    )
    assert _job_rows(job)  # matching settings: collected
    (job / ".hydra" / "config.yaml").write_text(
        OmegaConf.to_yaml(_cfg(d, search={"n_jobs": 1, "hidden": [5]}))
    )
    with pytest.raises(MissingArtifactError, match="search.hidden"):
        _job_rows(job)
    (job / ".hydra" / "overrides.yaml").write_text("{[")
    with pytest.raises(ConfigError, match="not a YAML list of overrides"):
        _job_overrides(job, d.parent)


def test_a_data_folder_reached_through_a_link_is_not_a_link_out(tmp_path):
    from boostnet.pipeline.lineage import check_stage_folder

    (tmp_path / "real" / "split").mkdir(parents=True)
    (tmp_path / "link").symlink_to(tmp_path / "real")
    check_stage_folder("paths.data_dir", tmp_path / "link", "split")  # inside, seen through the link


def test_two_stages_reading_different_leaves_of_a_section_compare_only_the_shared_ones():
    """train reads evaluate.band, steady_window_s, osc_window_s, diverge_v (the closed-loop
    selection); dagger reads evaluate.band and steady_window_s: dagger is not refused over a leaf it
    does not read, and still is over one both read."""
    from boostnet.pipeline.lineage import config_difference

    made = {"evaluate": {"band": 0.02, "steady_window_s": 0.01, "osc_window_s": 0.2, "diverge_v": 1000.0}}
    assert config_difference("train", made, {"evaluate": {"band": 0.02, "steady_window_s": 0.01}}) is None
    d = config_difference("train", made, {"evaluate": {"band": 0.03, "steady_window_s": 0.01}})
    assert d is not None and d[0].startswith("evaluate")
    assert config_difference("train", made, {"evaluate": None}) is not None  # absent: all leaves None


def _torn_split(tmp_path, monkeypatch, kill_staging=False):
    from boostnet.pipeline import lineage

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


def _lineage_data(tmp_path):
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


def test_timing_fields_inside_lists_are_masked_from_the_lineage_hash():
    import json

    from boostnet.pipeline.lineage import content_sha256

    a = json.dumps({"fits": [{"seed": 0, "fit_time_s": 1.0}]}).encode()
    b = json.dumps({"fits": [{"seed": 0, "fit_time_s": 2.5}]}).encode()
    c = json.dumps({"fits": [{"seed": 1, "fit_time_s": 1.0}]}).encode()
    assert content_sha256("x.json", a) == content_sha256("x.json", b) != content_sha256("x.json", c)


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
