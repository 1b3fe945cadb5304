"""Bounds before work, folders checked before a stage writes, one line for a failing write, and
scenario identity by content (issue #15): each refusal names the key and the limit."""

from __future__ import annotations

import errno
import hashlib
import json

import pytest
import yaml
from omegaconf import OmegaConf

from boostnet import artifact_io
from boostnet.errors import ConfigError
from boostnet.pipeline import runner
from boostnet.pipeline.callbacks import mark_variant
from boostnet.pipeline.seeding import write_mismatch_scenarios
from boostnet.report import collect
from boostnet.scenario import (
    MAX_DESCRIPTION,
    MAX_PERIODS,
    NAME_PATTERN,
    load_scenario,
    parse_scenario,
    shipped_names,
    shipped_sha256,
)

from .conftest import SCENARIO_DIR
from .stagehelp import files_under, make_cfg

OK = {"name": "ok", "duration_s": 0.1, "vref_v": [[0.0, 95.0]], "load_ohm": [[0.0, 20.0]]}
PLANT = {"l_h": 0.01, "c_f": 0.1}


def _cfg(tmp_path, *extra):
    return make_cfg(
        f"paths.data_dir={tmp_path}/data",
        f"paths.reports_dir={tmp_path}/reports",
        "scale=ci",
        "simulate.duration_s=0.01",
        "simulate.progress=false",
        *extra,
    )


# --- A write that fails: one line naming the path and the system's reason, exit 2 ------------
@pytest.mark.parametrize(
    "code", [errno.ENOSPC, errno.EROFS, errno.EACCES, errno.ELOOP], ids=["ENOSPC", "EROFS", "EACCES", "ELOOP"]
)
def test_a_failing_write_ends_in_one_line(tmp_path, monkeypatch, capsys, code):
    target = tmp_path / "data" / "simulate" / "samples.parquet"

    def refuse(df, path, *a, **k):
        raise OSError(code, __import__("os").strerror(code), str(path))

    monkeypatch.setattr(artifact_io, "write_parquet", refuse)
    with pytest.raises(SystemExit) as exit_:
        runner.main("simulate", _cfg(tmp_path))
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert exit_.value.code == 2 and len(lines) == 1, err
    assert lines[0].startswith(f"error: {target}: ") and f"[{errno.errorcode[code]}]" in lines[0]
    assert __import__("os").strerror(code) in lines[0] and "Traceback" not in err
    assert files_under(tmp_path / "data") == []


# --- Folders, checked before the stage writes -------------------------------------------------
def test_a_read_only_data_folder_is_refused_before_work(tmp_path, monkeypatch):
    monkeypatch.setattr(runner.os, "access", lambda *a, **k: False)  # root can write anywhere: pretend
    with pytest.raises(ConfigError, match=r"paths\.data_dir=.*a writable folder \(this one is read-only\)"):
        runner.run("simulate", _cfg(tmp_path))
    assert files_under(tmp_path / "data") == []


def test_a_data_folder_that_cannot_be_created_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(
        ConfigError, match=r"paths\.data_dir=.*can be created and written \(Not a directory\)"
    ):
        runner.run("simulate", _cfg(tmp_path, f"paths.data_dir={tmp_path}/file/data"))


def test_a_stage_folder_linked_out_of_the_data_folder_is_refused(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "data" / "simulate").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ConfigError, match="a stage folder inside"):
        runner.run("simulate", _cfg(tmp_path))
    assert files_under(tmp_path / "elsewhere") == []


def test_the_report_stage_checks_the_reports_folder(tmp_path):
    (tmp_path / "reports").write_text("a file")
    with pytest.raises(ConfigError, match=r"paths\.reports_dir=.*a folder \(this is a file\)"):
        runner.validate(_cfg(tmp_path), "report")


def test_equal_folders_are_refused_naming_both_keys(tmp_path):
    with pytest.raises(ConfigError) as err:
        runner.validate(_cfg(tmp_path, f"paths.reports_dir={tmp_path}/data"))
    assert "paths.reports_dir" in str(err.value) and "paths.data_dir" in str(err.value)


@pytest.mark.parametrize("text", ["{broken", "[]", '"a string"'])
def test_collect_names_a_broken_job_record(tmp_path, capsys, text):
    job = tmp_path / "sweep" / "a=1"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("- a=1\n")
    (job / "data" / "simulate").mkdir(parents=True)
    (job / "data" / "simulate" / "meta.json").write_text(text)
    with pytest.raises(SystemExit) as exit_:
        runner.collect_main(
            OmegaConf.create({"sweep_dir": str(tmp_path / "sweep"), "out": None, "dpi": 100}), collect.run
        )
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and "\n" not in err and "simulate/meta.json is not" in err, err
    assert not (tmp_path / "sweep" / "collect").exists()


# --- Sizes ----------------------------------------------------------------------------------
def test_periods_beyond_the_memory_are_refused(monkeypatch):
    monkeypatch.setattr(runner, "memory_bytes", lambda: 2**29)  # a 512 MiB machine
    with pytest.raises(ConfigError, match=r"evaluate\.controllers x .* half this machine.s 0\.5 GiB"):
        runner.validate(make_cfg())  # 6 controllers x 11 scenarios of 0.8 s at 20 kHz: ~400 MB


def test_general_episodes_beyond_the_memory_are_refused():
    with pytest.raises(ConfigError, match=r"dataset\.episodes x dataset\.duration_s x plant\.fs_hz"):
        runner.validate(make_cfg("dataset=general", "dataset.episodes=100000000"))


@pytest.mark.parametrize(
    "override, limit",
    [
        ("dataset.load_levels=100000000 simulate.duration_s=1", 10_000),  # 20 000 periods: MAX_EVENTS
        ("dataset.vref_levels=6000", 5000),  # 0.25 s at 20 kHz: 5000 periods, one level each at most
    ],
)
def test_general_levels_are_capped(override, limit):
    with pytest.raises(ConfigError, match=f"an integer in 1..{limit} "):
        runner.validate(make_cfg("dataset=general", *override.split()))


def test_one_run_is_capped_in_periods():
    sc = parse_scenario({**OK, "duration_s": 100.0})
    assert sc.check_timing(20_000, "s") == MAX_PERIODS
    with pytest.raises(ConfigError, match=f"1..{MAX_PERIODS} switching periods per run"):
        sc.check_timing(20_001, "s")


def test_events_closer_than_a_period_are_refused_with_both_times_and_the_period():
    sc = parse_scenario({**OK, "load_ohm": [[0.0, 20.0], [0.05, 10.0], [0.05004, 5.0]]})
    with pytest.raises(ConfigError) as err:
        sc.check_timing(20_000, "scenario my.yaml")
    msg = str(err.value)
    assert "scenario my.yaml: event times=[0.05, 0.05004]" in msg and "5e-05 s" in msg
    assert sc.check_timing(25_000, "s") == 2500  # 40 us apart: one period at 25 kHz is fine


def test_an_event_within_a_period_of_the_end_is_refused():
    sc = parse_scenario({**OK, "load_ohm": [[0.0, 20.0], [0.09999, 10.0]]})
    with pytest.raises(ConfigError, match=r"event times=\[0.09999, 0.1\]"):
        sc.check_timing(20_000, "s")


def test_too_many_hidden_sizes_are_refused():
    hidden = ",".join(str(j) for j in range(1, 102))
    with pytest.raises(
        ConfigError, match=r"search\.hidden='<101 sizes>'.*at most 100 distinct integers in 1\.\.1000"
    ):
        runner.validate(make_cfg(f"search.hidden=[{hidden}]"))
    runner.validate(make_cfg("search.hidden=[1,1000]"))  # the limits themselves are allowed


@pytest.mark.parametrize(
    "noise, ok", [({"vc_v": 100.0, "il_a": 100.0}, True), ({"vc_v": 100.5}, False), ({"il_a": 1e200}, False)]
)
def test_measurement_noise_is_bounded(noise, ok):
    if ok:
        assert parse_scenario({**OK, "noise": noise}).noise == noise
    else:
        with pytest.raises(ConfigError, match="a standard deviation in"):
            parse_scenario({**OK, "noise": noise})


# --- Names and descriptions that reach report.md and file names ------------------------------
def test_every_shipped_scenario_name_is_safe():
    for name in shipped_names(SCENARIO_DIR):
        assert NAME_PATTERN.fullmatch(name) and load_scenario(name, SCENARIO_DIR).name == name


@pytest.mark.parametrize(
    "name",
    ["<script>", "a|b", "a\nb", "a\rb", "a b", "../x", "-x", "", "x" * 65, "é", 3, ["a"], {"a": 1}, True],
)
def test_unsafe_names_are_refused(name):
    with pytest.raises(ConfigError, match=r"scenario: name=.*letters, digits"):
        parse_scenario({**OK, "name": name})


@pytest.mark.parametrize("name", ["a", "paper_normal+L1.2C0.9", "v1.0-x", "A" * 64])
def test_safe_names_are_accepted(name):
    assert parse_scenario({**OK, "name": name}).name == name


@pytest.mark.parametrize(
    "description", ["x" * (MAX_DESCRIPTION + 1), "a\nb", "a\rb", "a\x1b[31m", "a\u2028b", 42, ["a"], None]
)
def test_bad_descriptions_are_refused(description):
    with pytest.raises(ConfigError, match="scenario ok: description"):
        parse_scenario({**OK, "description": description})


def test_a_description_of_the_maximum_length_is_accepted():
    assert parse_scenario({**OK, "description": "é" * MAX_DESCRIPTION}).description == "é" * MAX_DESCRIPTION


# --- Identity: a shipped name means the shipped content --------------------------------------
def _shipped(name):
    return yaml.safe_load((SCENARIO_DIR / f"{name}.yaml").read_text())


def _user_file(tmp_path, raw):
    p = tmp_path / "user.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return str(p)


def test_a_copy_of_a_shipped_scenario_is_the_shipped_scenario(tmp_path):
    raw = _shipped("paper_normal")
    sc = load_scenario(_user_file(tmp_path, raw), SCENARIO_DIR)
    assert sc == load_scenario("paper_normal", SCENARIO_DIR) and sc.variant_of == ""


def test_a_user_file_reusing_a_shipped_name_is_refused(tmp_path):
    raw = {**_shipped("paper_normal"), "initial": {"vc_v": 90.0, "il_a": 0.0}}  # starts at 90 V
    with pytest.raises(ConfigError) as err:
        load_scenario(_user_file(tmp_path, raw), SCENARIO_DIR)
    msg = str(err.value)
    assert "reuses the shipped name 'paper_normal' but differs from" in msg and "paper_normal.yaml" in msg


def test_a_declared_variant_may_change_only_the_plant(tmp_path):
    raw = {**_shipped("paper_normal"), "plant": {"l_h": 0.008}, "variant_of": "paper_normal"}
    sc = load_scenario(_user_file(tmp_path, raw), SCENARIO_DIR)
    assert sc.variant_of == "paper_normal" and sc.to_dict()["variant_of"] == "paper_normal"
    with pytest.raises(ConfigError, match="changes only"):
        load_scenario(_user_file(tmp_path, {**raw, "initial": {"vc_v": 90.0, "il_a": 0.0}}), SCENARIO_DIR)
    with pytest.raises(ConfigError, match="variant_of"):
        parse_scenario({**OK, "variant_of": "paper_normal"})  # only a scenario's own name


def test_the_mismatch_sweep_files_load_as_declared_variants(tmp_path):
    target = tmp_path / "scenario" / "paper_load_double.yaml"
    for path in write_mismatch_scenarios([target], SCENARIO_DIR, PLANT, 1.2, 0.8):
        mark_variant(path)
    sc = load_scenario(str(target), SCENARIO_DIR)
    assert sc.name == "paper_load_double" and sc.variant_of == "paper_load_double"
    assert sc.plant["l_h"] == pytest.approx(0.012) and sc.plant["c_f"] == pytest.approx(0.08)


def test_shipped_sha256_is_the_hash_of_the_shipped_file():
    want = hashlib.sha256((SCENARIO_DIR / "paper_normal.yaml").read_bytes()).hexdigest()
    assert shipped_sha256("paper_normal", SCENARIO_DIR) == want
    assert shipped_sha256("nope", SCENARIO_DIR) is None and shipped_sha256("../config", SCENARIO_DIR) is None


def test_config_error_survives_json_and_pickle():
    import pickle

    e = ConfigError("k", "a\nb", "x")
    assert "\n" not in str(pickle.loads(pickle.dumps(e))) and json.dumps(str(e))
