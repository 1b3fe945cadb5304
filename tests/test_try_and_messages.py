"""Issue 32, item 8: did-you-mean for scenario names, override lines that lead with the override,
the try command's header, note, --list and zoom panels, a duration given in ms, readable
further-scenario figures, examples/my_scenario.yaml, and counted words in the singular."""

from __future__ import annotations

import importlib
import io
import pickle
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from PIL import Image

from boostnet.errors import ConfigError, OverrideError

from .report_fixture import write_fixtures
from .stagehelp import ROOT, TINY, is_fifo, make_cfg, make_fifo, one_line, py, run_evaluate

#: 60 ms: Vref 95 V, 100 V from 20 ms, 95 V again from 40 ms; the name in mixed case.
STEP = {
    "name": "my_Step",
    "duration_s": 0.06,
    "vref_v": [[0.0, 95.0], [0.02, 100.0], [0.04, 95.0]],
    "load_ohm": [[0.0, 20.0]],
    "initial": {"vc_v": 95.0, "il_a": 6.5},
}


@pytest.fixture
def step(tmp_path) -> Path:
    p = tmp_path / "step.yaml"
    p.write_text(yaml.safe_dump(STEP, sort_keys=False))
    return p


def try_cmd(*args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "boostnet.try", *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        timeout=timeout,
        check=False,
    )


def validate(*overrides):
    from boostnet.pipeline.runner import validate as check

    return check(make_cfg(*overrides))


# --- A mistyped scenario name ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "override, key, meant",
    [
        ("simulate.scenario=trian", "simulate.scenario", "train"),
        ("evaluate.scenarios=[paper_normal,paper_nromal]", "evaluate.scenarios", "paper_normal"),
        ("export.closed_loop=[paper_load_dubble]", "export.closed_loop", "paper_load_double"),
        ("dagger.heldout=[heldout_vref_step]", "dagger.heldout", "heldout_vref_steps"),
    ],
)
def test_a_mistyped_scenario_name_is_refused_with_did_you_mean_under_its_key(override, key, meant):
    with pytest.raises(ConfigError) as e:
        validate(override)
    line = str(e.value)
    assert line.startswith(f"{key}=") and f"(did you mean {meant}?)" in line, line
    assert line.index("did you mean") < line.index("shipped: [")  # the likely name before the list


def test_a_name_like_none_gets_the_list_only_and_try_names_its_argument():
    from boostnet.trial import run

    with pytest.raises(ConfigError) as e:
        validate("simulate.scenario=nonexistent")
    assert "did you mean" not in str(e.value) and "expected one of ['cpl_startup'" in str(e.value)
    with pytest.raises(ConfigError) as e:
        run(["mpc"], "paper_nromal")
    assert str(e.value).startswith(
        "scenario='paper_nromal' is not allowed"
    ) and "did you mean paper_normal?" in str(e.value)


# --- A mistyped override ---------------------------------------------------------------------------
def test_a_mistyped_override_in_try_is_named_alone_and_first():
    from boostnet.trial import compose

    with pytest.raises(OverrideError) as e:
        compose(["simulate.duraton_s=1"], "data")
    line = str(e.value)
    assert line.startswith("simulate.duraton_s=1 is not allowed: expected a key of simulate"), line
    assert "did you mean simulate.duration_s?" in line
    for never_typed in ("paths.data_dir", "evaluate.controllers", "evaluate.scenarios", "overrides="):
        assert never_typed not in line, line
    assert str(pickle.loads(pickle.dumps(e.value))) == line  # joblib workers send it back


def test_try_prints_that_line_and_hydra_reasons_lead_with_the_override(step, tmp_path):
    from boostnet.pipeline.entry import composition_error

    r = try_cmd(step, "mpc", "plant=papr", "--out", tmp_path / "f.png")
    err = r.stderr.decode().strip().splitlines()
    assert r.returncode == 2 and len(err) == 1, err
    assert err[0].startswith("error: plant=papr is not allowed: expected one of ['paper', 'paper_100uF'"), err
    assert "evaluate.scenarios" not in err[0] and not (tmp_path / "f.png").exists()
    line = composition_error("config", ["seed=1", "+seed=3"])
    assert line.startswith("+seed=3 is not allowed: expected an override that composes (Could not append"), (
        line
    )
    line = composition_error("config", ["+plant=paper"])
    assert line.startswith("+plant=paper is not allowed") and "appears more than once" in line, line


# --- A duration in ms ------------------------------------------------------------------------------
def test_a_duration_meant_in_ms_is_refused_with_the_unit(tmp_path):
    from boostnet.pipeline.paths import SCENARIO_DIR
    from boostnet.scenario import load_scenario

    p = tmp_path / "ms.yaml"
    p.write_text(yaml.safe_dump(dict(STEP, name="ms", duration_s=750, vref_v=[[0.0, 95.0]])))
    with pytest.raises(ConfigError) as e:
        load_scenario(str(p), SCENARIO_DIR, ROOT).check_timing(20000.0, f"scenario {p}")
    line = str(e.value)
    assert "1..2000000 switching periods per run" in line
    assert line.endswith("; duration_s is in seconds: 750 s = 15 000 000 periods; did you mean 0.75?"), line
    with pytest.raises(ConfigError) as e:
        validate("simulate.duration_s=750")
    assert str(e.value).endswith("(0, 100] s; duration_s is in seconds: 750 s; did you mean 0.75?"), str(
        e.value
    )
    with pytest.raises(ConfigError) as e:  # no reading makes it fit: no hint
        validate("simulate.duration_s=750000")
    assert "did you mean" not in str(e.value)


# --- The try command ------------------------------------------------------------------------------
def test_try_header_as_given_and_the_note_names_the_flag(step, tmp_path):
    r = try_cmd(step, "--data-dir", tmp_path / "empty", "--out", tmp_path / "f.png")
    assert r.returncode == 0, r.stderr.decode()
    out = r.stdout.decode().splitlines()
    assert out[0] == "my_Step", out[0]  # the name exactly as the file gives it
    notes = [ln for ln in out if ln.startswith("note:")]
    assert len(notes) == 1 and "ann_br skipped" in notes[0], out
    assert "or --data-dir a data folder with train/br/" in notes[0] and "data_dir=" not in notes[0], notes
    assert (tmp_path / "f.png").stat().st_size > 1000


def test_try_list(capsys):
    import importlib

    main = importlib.import_module("boostnet.try").main
    assert main(["--list"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^  paper_normal +Fig\. 7: ", out, flags=re.M), out
    assert (
        "controllers: mpc (default), ann_br (default), ann_mlp, pi_paper, pi_tuned (default), fixed_duty"
        in out
    )
    assert "plants (plant=<name>): paper, paper_100uF, uppaal_gym" in out
    assert "experts (expert=<name>): mpc, mpc_100uF, mpc_long, paper_literal" in out
    assert main([]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: scenario=None is not allowed") and "--list" in err[0]


# --- The try figure's zoom panels and the report's further scenarios ------------------------------
def _captured(monkeypatch):
    """The matplotlib Figure a figure function draws (png() captured; returns a tiny PNG)."""
    from boostnet.report import figures

    seen = []
    real = figures.png

    def keep(fig, dpi):
        seen.append((fig, dpi))
        return real(fig, 10)

    monkeypatch.setattr(figures, "png", keep)
    return seen


def test_the_zoom_panels_follow_the_references_of_their_window(step, monkeypatch):
    """(a) 0-40 ms holds the 95 -> 100 V step: its panel shows both levels (it showed 95 V +- 2 %
    around the run's median reference, the 100 V off scale); (b) after the step back to 95 V."""
    from boostnet.trial import run

    trial = run(["pi_tuned"], str(step))
    seen = _captured(monkeypatch)
    trial.figure()
    ((fig, _),) = seen
    zoom_a, zoom_b = fig.axes[2], fig.axes[3]  # axv, axi, then the voltage zooms
    lo, hi = zoom_a.get_ylim()
    assert lo <= 95.0 and hi >= 100.0 and lo > 90.0 and hi < 105.0, (lo, hi)  # a zoom, not the whole rise
    lo, hi = zoom_b.get_ylim()  # 20-60 ms: references 100 and 95 V again
    assert lo <= 95.0 and hi >= 100.0, (lo, hi)


def test_further_scenario_figures_are_as_wide_as_the_others_with_a_legend_to_read(step, monkeypatch):
    from dataclasses import asdict

    from boostnet.report import figures
    from boostnet.trial import run

    trial = run(["mpc", "pi_tuned"], str(step))
    opts = dict(asdict(trial.settings.report), steady_window_s=0.01, dpi=100)
    data, _ = figures.compact_trace_figure(trial.traces, trial.view(), "my_Step", opts)
    im = Image.open(io.BytesIO(data))
    assert im.size[0] >= 900 and im.mode == "P", (im.size, im.mode)  # 648 px before; 256 colours
    again, _ = figures.compact_trace_figure(trial.traces, trial.view(), "my_Step", opts)
    assert again == data  # deterministic
    seen = _captured(monkeypatch)
    figures.compact_trace_figure(trial.traces, trial.view(), "my_Step", opts)
    ((fig, dpi),) = seen
    assert dpi == 100 and fig.get_size_inches()[0] >= 11  # the report's dpi, the trace figures' width
    (legend,) = fig.legends
    assert min(t.get_fontsize() for t in legend.get_texts()) >= 9.5  # 7.5 pt before


# --- examples/my_scenario.yaml ----------------------------------------------------------------------
def test_the_example_scenario_loads_and_runs():
    from boostnet.pipeline.paths import SCENARIO_DIR
    from boostnet.scenario import load_scenario
    from boostnet.trial import run

    sc = load_scenario("examples/my_scenario.yaml", SCENARIO_DIR, ROOT)
    assert sc.name == "my_scenario" and sc.description and sc.event_times() == [0.25, 0.4]
    trial = run(["pi_tuned"], "examples/my_scenario.yaml")
    assert trial.regulates("pi_tuned"), trial.table()
    # its commented keys are valid too, uncommented
    text = (ROOT / "examples" / "my_scenario.yaml").read_text()
    raw = yaml.safe_load(re.sub(r"^# ([a-z_]+: )", r"\1", text, flags=re.M))
    assert {"vin_v", "initial", "noise", "plant", "delay_periods"} <= set(raw)
    from boostnet.scenario import parse_scenario

    assert parse_scenario(raw).delay_periods == 1


# --- Counted words -----------------------------------------------------------------------------
def test_counts_take_the_singular_for_one():
    from boostnet.text import noun, plural

    assert plural(1, "controller") == "1 controller" and plural(2, "controller") == "2 controllers"
    assert plural(0, "scenario") == "0 scenarios" and noun(1, "switch sequence") == "switch sequence"
    assert plural(3, "child", "children") == "3 children"


def test_no_count_is_written_with_s_in_brackets():
    """'{n} run(s)', '{n} seed(s)': every such f-string uses boostnet.text.plural instead."""
    bad = []
    for folder in ("boostnet", "bench", "tools", "stages"):
        for f in sorted((ROOT / folder).rglob("*.py")):
            for k, line in enumerate(f.read_text().splitlines(), 1):
                if re.search(r"\}\s+[a-z][a-z ]*[a-z]\(s\)", line):  # not "fit (s)", a unit
                    bad.append(f"{f.relative_to(ROOT)}:{k}: {line.strip()}")
    assert bad == []


@pytest.mark.parametrize(
    "module, args", [("boostnet.try", ["paper_normal", "mpc", "scale=ci"]), ("boostnet.bus", ["bus_share"])]
)
def test_try_and_bus_out_onto_a_fifo_is_one_line_exit_2(tmp_path, capsys, module, args):
    p = make_fifo(tmp_path)
    rc = importlib.import_module(module).main([*args, "--out", str(p)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: --out=") and "regular file" in err[0]
    assert is_fifo(p)


def test_an_out_path_with_a_line_break_is_reported_on_one_line(tmp_path, capsys):
    bad = tmp_path / "no\nsuch" / "x.png"
    (tmp_path / "no\nsuch").write_text("a file, so the folder cannot be made")
    rc = importlib.import_module("boostnet.try").main(["paper_normal", "mpc", "scale=ci", "--out", str(bad)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: "), err


def test_try_prints_the_table_writes_the_figure_and_gives_the_evaluate_stages_numbers(tiny, tmp_path):
    fig = tmp_path / "out" / "fig.png"
    r = py(
        "-m",
        "boostnet.try",
        str(tiny),
        "mpc",
        "pi_tuned",
        "--out",
        str(fig),
        "--data-dir",
        str(tmp_path / "none"),
    )
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert out[0] == f"tiny_step: {TINY['description']}"
    header = out[1].split()
    assert header[:3] == ["controller", "segment", "settle"] and header[-1] == "regulates"
    rows = [line for line in out if line.startswith(("mpc ", "pi_tuned "))]
    assert [row.split()[0] for row in rows] == ["mpc", "mpc", "pi_tuned", "pi_tuned"]  # two segments each
    assert out[-1] == f"figure: {fig}"
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 20_000

    # The oracle: the evaluate stage on the same scenario and controllers writes the same metrics.
    stage = run_evaluate(tmp_path, f"['{tiny}']", "[mpc,pi_tuned]")
    from boostnet.trial import run

    trial = run(["mpc", "pi_tuned"], str(tiny), data_dir=tmp_path / "none")
    pd.testing.assert_frame_equal(trial.metrics.reset_index(drop=True), stage.reset_index(drop=True))
    # ... and the printed table shows those numbers (ss err of segment 1, in V, 3 decimals).
    ss = trial.metric("mpc", "steady_state_error_v", 1)
    assert f"{ss:.3f}" in rows[1].split()
    assert set(trial.traces.columns) >= {"controller", "t_s", "vc_v", "il_a", "vref_v"}


def test_try_uses_the_trained_networks_when_there_and_says_how_to_make_them_when_not(tmp_path, tiny):
    from boostnet.trial import run

    empty = run(None, str(tiny), data_dir=tmp_path / "empty")  # default controllers: ann_br is skipped
    assert empty.controllers == ["mpc", "pi_tuned"]
    assert len(empty.notes) == 1 and "ann_br skipped" in empty.notes[0] and "make train" in empty.notes[0]
    r = py("-m", "boostnet.try", str(tiny), "ann_br", "--data-dir", str(tmp_path / "empty"))
    assert r.returncode == 2 and "empty/train is missing" in one_line(r) and "make train" in one_line(r)

    data = write_fixtures(tmp_path / "data")  # synthetic networks with their lineage records
    full = run(None, str(tiny), data_dir=data)
    assert full.controllers == ["mpc", "ann_br", "pi_tuned"] and not full.notes
    assert 0.0 <= full.metric("ann_br", "mpc_agreement") <= 1.0  # the ANN runs beside the expert


@pytest.mark.parametrize(
    "args, says",
    [
        (["nope_scenario"], "nope_scenario"),
        (["@", "mpc", "nocontroller"], "controller='nocontroller' is not allowed"),
        (["@", "mpc", "plant.lh=0.01"], "did you mean plant.l_h?"),
        (["@", "mpc", "plant=nope"], "plant=nope is not allowed: expected one of"),
        (["@", "mpc", "expert.horizon=0"], "expert.horizon"),
        (["@", "mpc", "mpc"], "distinct"),
        (["@", "mpc", "--dpi", "0"], "--dpi=0 is not allowed: expected an integer in 10..600"),
        (["@", "mpc", "--out", "/"], "--out='/' is not allowed: expected a file path"),
    ],
)
def test_try_refuses_bad_input_in_one_line(tiny, tmp_path, args, says):
    args = [str(tiny) if a == "@" else a for a in args]
    out = [] if "--out" in args else ["--out", str(tmp_path / "f.png")]
    r = py("-m", "boostnet.try", *args, *out)
    assert r.returncode == 2 and says in one_line(r), r.stderr
    assert not (tmp_path / "f.png").exists()
