"""The simulate stage: artifacts per docs/contract.md, determinism, one-line errors that write nothing."""

import json

import pandas as pd
import pytest

from boostnet.pipeline import simulate as stage

from .stagehelp import files_under, make_cfg, run_stage


def test_simulate_ci_scale_writes_contract_artifacts(tmp_path):
    cfg = make_cfg(f"paths.data_dir={tmp_path}", "scale=ci", "simulate.progress=false")
    meta = stage.run(cfg)
    df = pd.read_parquet(tmp_path / "simulate" / "samples.parquet")
    assert list(df.columns[:5]) == ["t_s", "vref_v", "vc_v", "il_a", "s_opt"]
    assert len(df) == 6001 and set(df["s_opt"]) == {0, 1}
    for c in ("t_s", "vref_v", "vc_v", "il_a"):
        assert df[c].dtype == "float64"
    assert pd.api.types.is_integer_dtype(df["s_opt"])
    on = json.loads((tmp_path / "simulate" / "meta.json").read_text())
    assert on["rows"] == 6001 and on["rows_per_class"]["1"] == int(df["s_opt"].sum())
    assert on["seed"] == 0 and meta["scenario"]["name"] == "train"


def test_same_seed_same_bytes_other_seed_other_samples(tmp_path):
    outs = []
    for j, seed in enumerate((0, 0, 1)):
        d = tmp_path / str(j)
        stage.run(make_cfg(f"paths.data_dir={d}", "scale=ci", "simulate.progress=false", f"seed={seed}"))
        outs.append({p.name: p.read_bytes() for p in (d / "simulate").glob("*") if p.name != "timing.json"})
    assert outs[0] == outs[1]
    assert outs[0]["samples.parquet"] != outs[2]["samples.parquet"]


@pytest.mark.parametrize(
    "override,needle",
    [
        ("plant.l_h=-0.01", "plant.l_h"),
        ("simulate.scenario=nonexistent", "paper_normal"),
        ("plant.vin_v=120", "cannot step down"),
        ("expert.horizon=12", "expert.horizon"),
        ("seed=-3", "seed"),
        ("simulate.duration_s=abc", "simulate.duration_s"),
        ("simulate.duration_s=true", "simulate.duration_s"),
        ("simulate.duration_s=inf", "simulate.duration_s"),
    ],
)
def test_bad_input_one_line_nonzero_exit_nothing_written(tmp_path, override, needle):
    out = tmp_path / "data"
    r = run_stage("simulate", f"paths.data_dir={out}", override, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert files_under(out) == []


def test_unsorted_scenario_file_by_path(tmp_path):
    sc = tmp_path / "bad.yaml"
    sc.write_text(
        "name: bad\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0], [0.05, 10.0], [0.02, 5.0]]\n"
    )
    out = tmp_path / "data"
    r = run_stage("simulate", f"paths.data_dir={out}", f"simulate.scenario={sc}", cwd=tmp_path)
    assert r.returncode == 2 and "sorted" in r.stderr and files_under(out) == []


def test_episodes_are_further_draws_of_the_scenario_the_first_the_one_episode(tmp_path, monkeypatch):
    """simulate.episodes = 3: three draws of the training scenario's random loads from one stream,
    each from the scenario's initial state; the first is the single-episode data, sample for sample.
    The scenario file is read once for all of them and the feature-set episodes (no episode can come
    from another version of the file)."""
    from boostnet import scenario

    reads, real = [], scenario.read_yaml
    monkeypatch.setattr(scenario, "read_yaml", lambda path: reads.append(path.name) or real(path))
    one, three = tmp_path / "one", tmp_path / "three"
    common = ("scale=ci", "simulate.progress=false", "simulate.duration_s=0.05")
    stage.run(make_cfg(f"paths.data_dir={one}", *common))
    reads.clear()
    meta = stage.run(make_cfg(f"paths.data_dir={three}", *common, "simulate.episodes=3"))
    assert reads.count("train.yaml") == 1, reads
    a = pd.read_parquet(one / "simulate" / "samples.parquet")
    b = pd.read_parquet(three / "simulate" / "samples.parquet")
    assert "episode" not in a.columns and list(b["episode"].unique()) == [0, 1, 2]
    assert len(b) == 3 * len(a) == 3 * 1001 and meta["rows"] == len(b)
    first = b[b["episode"] == 0].drop(columns="episode").reset_index(drop=True)
    pd.testing.assert_frame_equal(first, a)
    starts = b.groupby("episode").head(1)
    assert (starts["t_s"] == 0).all() and (starts["vc_v"] == a["vc_v"].iloc[0]).all()
    loads = [str(e["load_ohm"]) for e in meta["episodes"]]
    assert len(meta["episodes"]) == 3 and len(set(loads)) == 3, loads  # the loads drawn afresh
    assert b.groupby("episode")["load_ohm"].first().nunique() == 3


def test_bad_episode_count_is_one_line(tmp_path):
    for v in ("0", "1.5", "true", "1001"):
        r = run_stage("simulate", f"paths.data_dir={tmp_path / 'd'}", f"simulate.episodes={v}", cwd=tmp_path)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and "simulate.episodes" in lines[0], (v, r.stderr)
        assert "an integer in 1..1000" in lines[0], lines[0]
    assert files_under(tmp_path / "d") == []


def test_the_paper_episode_keys_are_refused_with_the_general_dataset(tmp_path):
    """dataset=general draws dataset.episodes with dataset.stride: simulate.episodes / stride would
    silently do nothing there, so they are refused in one line before any work."""
    for key in ("episodes", "stride"):
        r = run_stage(
            "simulate",
            f"paths.data_dir={tmp_path / 'd'}",
            "dataset=general",
            f"simulate.{key}=2",
            cwd=tmp_path,
        )
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1, r.stderr
        assert f"simulate.{key}=2" in lines[0] and f"dataset.{key}" in lines[0], lines[0]
    assert files_under(tmp_path / "d") == []
