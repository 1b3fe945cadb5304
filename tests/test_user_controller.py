"""Your own controller (issue 32, item 2): through the Python API, the command line and the
evaluate stage's config, with one clear line for a bad one."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from boostnet.controllers.base import Controller
from boostnet.controllers.fixed import FixedDuty
from boostnet.errors import ConfigError, SimulationError
from boostnet.pipeline import evaluate as evaluate_stage
from boostnet.pipeline import settings
from boostnet.pipeline.runner import validate
from boostnet.trial import run

from .stagehelp import ROOT, files_under, make_cfg

EXAMPLE = ROOT / "examples" / "hysteresis.py"
TINY = """name: tiny_own
duration_s: 0.02
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0], [0.01, 10.0]]
vin_v: [[0.0, 70.0]]
initial: {vc_v: 90.0, il_a: 5.0}
"""


@pytest.fixture
def tiny(tmp_path):
    p = tmp_path / "tiny_own.yaml"
    p.write_text(TINY)
    return p


class BangBang(Controller):
    """Switch ON while the voltage is below the reference (no ``name``: named by its class)."""

    def decide(self, vc_v, il_a, vref_v, ctx):
        return (vc_v < vref_v).astype(float)


class Counting(Controller):
    name = "counting"

    def reset(self, ctx):
        self.calls, self.batch = 0, ctx.batch

    def decide(self, vc_v, il_a, vref_v, ctx):
        self.calls += 1
        return np.where(il_a < 10.0, 1.0, 0.0)


# --- 1. the Python API ----------------------------------------------------------------------------
def test_an_instance_runs_beside_a_registry_name_and_is_named_by_its_class(tiny, tmp_path):
    t = run(["fixed_duty", BangBang()], str(tiny), data_dir=tmp_path / "data")
    assert t.controllers == ["fixed_duty", "BangBang"]
    tr = t.traces[t.traces["controller"] == "BangBang"]
    assert len(tr) == 401  # 0.02 s at 20 kHz, both ends
    # the applied switch state is the controller's own decision at the state it measured (no noise)
    np.testing.assert_array_equal(tr["s"].to_numpy(), (tr["vc_v"] < tr["vref_v"]).to_numpy(dtype=float))
    assert set(t.metrics[t.metrics["controller"] == "BangBang"]["segment"]) == {0, 1}
    assert "BangBang" in t.table()
    png, _ = t.figure(dpi=30)
    assert png.startswith(b"\x89PNG")


def test_an_instance_gives_the_numbers_of_the_same_controller_from_the_registry(tiny, tmp_path):
    """The wrapper changes nothing: the shipped FixedDuty passed as an object under another name
    gives every metric of the registry's fixed_duty (same config: controllers.fixed_duty.duty)."""
    t = run(["fixed_duty", _renamed(FixedDuty(duty=0.3), "mine")], str(tiny), data_dir=tmp_path / "data")
    m = t.metrics.set_index(["controller", "segment", "metric"])["value"]
    ours, theirs = m.loc["mine"], m.loc["fixed_duty"]
    assert len(ours) > 20
    pd.testing.assert_series_equal(ours, theirs)
    assert t.metric("mine", "duty_mean") == pytest.approx(0.3)


def _renamed(ctrl, name):
    ctrl.name = name
    return ctrl


def test_the_shipped_example_runs_and_reads_its_parameters(tiny, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE.parent))
    from hysteresis import Hysteresis

    t = run([Hysteresis(band_a=0.5), _renamed(Hysteresis(band_a=3.0), "wide")], str(tiny), data_dir=tmp_path)
    assert t.controllers == ["hysteresis", "wide"]
    f = {c: t.metric(c, "switching_freq_hz", 1) for c in t.controllers}
    assert f["hysteresis"] > 1.5 * f["wide"] > 0  # a narrower band switches more often


def test_a_controller_object_is_refused_in_one_line_when_it_cannot_run(tiny, tmp_path):
    class Unnamed:
        def decide(self, vc_v, il_a, vref_v, ctx):
            return vc_v * 0

    cases = [
        ([BangBang(), BangBang()], "distinct names"),
        ([BangBang], "an instance: BangBang(...)"),
        ([Unnamed()], "a boostnet.controllers.base.Controller object"),
        ([_renamed(BangBang(), "two words")], "BangBang.name='two words'"),
        (["mpc", "nope"], "'nope'"),
    ]
    for ctrls, needle in cases:
        with pytest.raises(ConfigError) as exc:
            run(ctrls, str(tiny), data_dir=tmp_path)
        assert needle in str(exc.value) and "\n" not in str(exc.value), (ctrls, str(exc.value))


class Column(Controller):
    name = "column"

    def decide(self, vc_v, il_a, vref_v, ctx):
        return np.zeros((vc_v.size, 1))


class Half(Controller):
    name = "half"

    def decide(self, vc_v, il_a, vref_v, ctx):
        return np.full(vc_v.shape, 0.5)  # a duty, but pwm is False


def test_decisions_of_the_wrong_shape_or_kind_end_the_run_in_one_line(tiny, tmp_path):
    with pytest.raises(SimulationError, match=r"controller column: decide returned shape \(1, 1\) at t=0 s"):
        run([Column()], str(tiny), data_dir=tmp_path)
    with pytest.raises(SimulationError, match=r"controller half: decide returned 0.5 .*switch states 0 or 1"):
        run([Half()], str(tiny), data_dir=tmp_path)
    half = Half()
    half.pwm = True  # as a duty it is fine
    assert run([half], str(tiny), data_dir=tmp_path).metric("half", "duty_mean") == pytest.approx(0.5)


def test_reset_and_decide_see_the_batch(tiny, tmp_path):
    c = Counting()
    run([c], str(tiny), data_dir=tmp_path)
    assert c.batch == 1 and c.calls == 401


def test_a_config_entry_runs_by_its_name_through_the_api_and_the_command_line(tiny, tmp_path, monkeypatch):
    """A ``controllers.<name>`` entry given as an override is a name for run() and the command line."""
    mod = _module(tmp_path, "myhyst_entry")
    monkeypatch.syspath_prepend(str(tmp_path))
    entry = f"+controllers.mine={{_target_:{mod}.Hysteresis,band_a:0.5}}"
    t = run(["fixed_duty", "mine"], str(tiny), entry, data_dir=tmp_path)
    direct = run([_renamed(__import__(mod).Hysteresis(band_a=0.5), "mine")], str(tiny), data_dir=tmp_path)
    assert t.controllers == ["fixed_duty", "mine"]
    pd.testing.assert_frame_equal(
        t.metrics[t.metrics["controller"] == "mine"].reset_index(drop=True), direct.metrics
    )
    with pytest.raises(ConfigError, match="controller='other' is not allowed"):
        run(["other"], str(tiny), entry, data_dir=tmp_path)
    out = tmp_path / "fig.png"
    err = _main_err(
        __import__("boostnet.try", fromlist=["main"]).main, [str(tiny), "mine", entry, "--out", str(out)]
    )
    assert err == (0, []) and out.read_bytes().startswith(b"\x89PNG")


# --- 2. the command line --------------------------------------------------------------------------
def _module(tmp_path, name="myhyst"):
    shutil.copy(EXAMPLE, tmp_path / f"{name}.py")
    return name


def _try(tmp_path, *args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return subprocess.run(
        [sys.executable, "-m", "boostnet.try", *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_command_line_takes_module_class_with_keyword_parameters(tiny, tmp_path):
    mod = _module(tmp_path)
    out = tmp_path / "fig.png"
    r = _try(
        tmp_path, str(tiny), "fixed_duty", f"{mod}:Hysteresis(band_a=0.5, i_max_a=30)", "--out", str(out)
    )
    assert r.returncode == 0, r.stderr
    rows = [ln.split() for ln in r.stdout.splitlines()]
    assert [ln[0] for ln in rows if ln and ln[0] in ("fixed_duty", "hysteresis")] == ["fixed_duty"] * 2 + [
        "hysteresis"
    ] * 2
    assert re.search(
        r"regulates \(whole scenario, every segment\): fixed_duty (yes|no), hysteresis (yes|no)", r.stdout
    )
    assert out.read_bytes().startswith(b"\x89PNG")


def test_a_bad_module_class_is_one_line_and_exit_2_with_no_figure(tiny, tmp_path):
    mod = _module(tmp_path)
    (tmp_path / "broken.py").write_text("import numpy\nraise RuntimeError('on import')\n")
    out = tmp_path / "fig.png"
    cases = [
        ("nosuchmodule:Hysteresis", "there is no module 'nosuchmodule'"),
        (f"{mod}:Nope", "it has no 'Nope'; its controllers: ['Hysteresis']"),
        (f"{mod}:np", "a subclass of boostnet.controllers.base.Controller"),
        (f"{mod}:Hysteresis(band_x=1)", f"{mod}:Hysteresis.band_x=1 is not allowed"),
        (f"{mod}:Hysteresis(band_a=-1)", "ValueError: band_a and i_max_a must be > 0"),
        (f"{mod}:Hysteresis(band_a=open)", "literal values"),
        ("broken:X", "RuntimeError: on import"),
        (f"{mod}.Hysteresis", "a colon between module and class"),
    ]
    r = _try(tmp_path, str(tiny), cases[0][0], "--out", str(out))  # as users run it
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and cases[0][1] in r.stderr, r.stderr
    main = __import__("boostnet.try", fromlist=["main"]).main
    sys.path.insert(0, str(tmp_path))
    try:
        for spec, needle in cases[1:]:
            err = _main_err(main, [str(tiny), "mpc", spec, "--out", str(out)])
            assert err[0] == 2 and len(err[1]) == 1 and err[1][0].startswith("error: "), (spec, err)
            assert needle in err[1][0], (spec, err)
    finally:
        sys.path.remove(str(tmp_path))
        for m in (mod, "broken"):
            sys.modules.pop(m, None)
    assert not out.exists()


def _main_err(main, argv):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stderr(buf):
        rc = main(argv)
    return rc, [ln for ln in buf.getvalue().splitlines() if ln.strip()]


# --- 3. the evaluate stage, from config -----------------------------------------------------------
def _evaluate(tmp_path, *overrides):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "stages.evaluate",
            f"paths.data_dir={tmp_path / 'data'}",
            "evaluate.literal_check=false",
            "evaluate.progress=false",
            *overrides,
            f"hydra.run.dir={tmp_path / 'hydra'}",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_evaluate_stage_runs_a_target_entry_with_its_parameters(tiny, tmp_path, monkeypatch):
    mod = _module(tmp_path)
    r = _evaluate(
        tmp_path,
        f"evaluate.scenarios=[{tiny}]",
        "evaluate.controllers=[fixed_duty,my_hyst]",
        f"+controllers.my_hyst={{_target_:{mod}.Hysteresis,band_a:0.5}}",
    )
    assert r.returncode == 0, r.stderr
    ev = tmp_path / "data" / "evaluate"
    me = pd.read_parquet(ev / "metrics.parquet")
    assert list(dict.fromkeys(me["controller"])) == ["fixed_duty", "my_hyst"]
    # the stage's numbers are the API's for the same object under the same name
    monkeypatch.syspath_prepend(str(tmp_path))
    own = __import__(mod).Hysteresis(band_a=0.5)
    t = run([_renamed(own, "my_hyst")], str(tiny), data_dir=tmp_path / "data")
    stage_rows = me[me["controller"] == "my_hyst"].reset_index(drop=True)
    pd.testing.assert_frame_equal(stage_rows, t.metrics.reset_index(drop=True))
    meta = json.loads((ev / "meta.json").read_text())
    rec = meta["user_controllers"]["my_hyst"]
    assert rec["target"] == f"{mod}.Hysteresis" and rec["params"] == {"band_a": 0.5}
    assert rec["module_sha256"] == hashlib.sha256((tmp_path / f"{mod}.py").read_bytes()).hexdigest()
    assert meta["config"]["controllers"]["my_hyst"]["_target_"] == f"{mod}.Hysteresis"


def test_a_bad_target_is_refused_in_one_line_naming_the_key_and_nothing_is_written(tiny, tmp_path):
    _module(tmp_path)
    r = _evaluate(
        tmp_path,
        f"evaluate.scenarios=[{tiny}]",
        "evaluate.controllers=[mpc,my_hyst]",
        "+controllers.my_hyst={_target_:myhyst.Hystersis,band_a:0.5}",
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("error: controllers.my_hyst._target_='myhyst.Hystersis' is not allowed")
    assert "it has no 'Hystersis'" in lines[0]
    assert files_under(tmp_path / "data") == []


@pytest.mark.parametrize(
    "overrides,needle",
    [
        (["+controllers.mine={_target_:myhyst.Hysteresis,band_v:0.5}"], "controllers.mine.band_v=0.5"),
        (["+controllers.mine={_target_:myhyst.Hysteresis,band_a:0}"], "controllers.mine={'band_a': 0}"),
        (["+controllers.mine={_target_:nosuch.Hysteresis}"], "there is no module 'nosuch'"),
        (["+controllers.mine={_target_:'not a path'}"], "controllers.mine._target_='not a path'"),
        (["+controllers.mpc={_target_:myhyst.Hysteresis}"], "a name other than the shipped ones"),
        (["+controllers.mine={band_a:1}"], "controllers.mine={'band_a': 1}"),
        (
            ["evaluate.controllers=[mpc,mine]"],
            "(your own controller: a controllers.<name> entry with _target_)",
        ),
    ],
)
def test_bad_entries_are_refused_before_any_work(tmp_path, monkeypatch, overrides, needle):
    _module(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "myhyst", raising=False)
    cfg = make_cfg(f"paths.data_dir={tmp_path / 'data'}", "evaluate.scenarios=[paper_normal]", *overrides)
    with pytest.raises(ConfigError) as exc:
        validate(cfg, "evaluate")
    assert needle in str(exc.value), str(exc.value)


def test_shipped_controllers_keep_their_settings_and_no_user_record(tiny, tmp_path):
    st = settings.load(make_cfg())
    assert st.controllers.user == {} and st.controllers.fixed_duty.duty == 0.3
    meta = evaluate_stage.run(
        make_cfg(
            f"paths.data_dir={tmp_path}",
            "evaluate.controllers=[fixed_duty]",
            f"evaluate.scenarios=[{tiny}]",
            "evaluate.literal_check=false",
            "evaluate.progress=false",
        )
    )
    assert "user_controllers" not in meta
