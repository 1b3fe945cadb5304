"""Hardening: bad inputs, killed stages, truncated and stale artifacts, properties, determinism."""

import hashlib
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from boostnet.errors import ConfigError, MissingArtifactError
from boostnet.pipeline.lineage import adopt
from boostnet.scenario import parse_scenario

from .bad_inputs import CASES, materialise
from .stagehelp import ROOT, files_under, make_cfg, run_stage

# Subprocess (the real command line: exit status, stderr) for one case per stage; in-process for
# the rest (same code path below the Hydra entry point, ~3 s of imports cheaper per case).
_ON_THE_COMMAND_LINE = {
    "negative inductance",
    "unknown scenario name",
    "scenario file with unsorted step times",
    "split fractions not summing to 1",
    "hidden size 0",
    "unknown model name",
    "unknown controller name",
    "unknown key in a config section (names the known keys)",
    "a seed beyond 31 bits (seed + restart must be a 32-bit seed)",
    "missing input (samples.parquet): names the stage to run",
    "binary scenario file",
    "data folder that is a symlink loop",
    "user file named paper_normal that starts at 90 V",
    "a mistyped key (Hydra)",
    "an unknown plant preset",
    "a sweep (a,b) without -m",
    "Hydra's own sweeper settings given a mapping (once a traceback)",
}
SUBPROCESS = {j for j, c in enumerate(CASES) if c[3] in _ON_THE_COMMAND_LINE}


@pytest.mark.parametrize(
    "j", sorted(SUBPROCESS), ids=[f"{CASES[j][0]}:{CASES[j][3]}" for j in sorted(SUBPROCESS)]
)
def test_bad_input_command_line(tmp_path, j):
    stage, overrides, needle, what = CASES[j]
    out = tmp_path / "data"
    r = run_stage(stage, f"paths.data_dir={out}", *materialise(overrides, tmp_path), cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr and files_under(out) == []


@pytest.mark.parametrize(
    "j",
    [j for j in range(len(CASES)) if j not in SUBPROCESS],
    ids=[f"{c[0]}:{c[3]}" for j, c in enumerate(CASES) if j not in SUBPROCESS],
)
def test_bad_input_in_process(tmp_path, j):
    stage, overrides, needle, what = CASES[j]
    out = tmp_path / "data"
    cfg = make_cfg(f"paths.data_dir={out}", *materialise(overrides, tmp_path))
    with pytest.raises((ConfigError, MissingArtifactError)) as err:
        _run(stage, cfg)
    assert needle in str(err.value) and "\n" not in str(err.value)
    assert files_under(out) == []


SMALL = ("search.hidden=[2,4]", "search.seeds=1", "evaluate.scenarios=[paper_load_double]")


def _ci(d, *extra):
    return make_cfg(
        f"paths.data_dir={d}", f"paths.reports_dir={d}_reports", "scale=ci", "simulate.progress=false", *extra
    )


def _run(stage_name, cfg):
    from boostnet.pipeline.runner import run

    return run(stage_name, cfg)


def test_truncated_parquet_gives_clear_error(tmp_path):
    _run("simulate", _ci(tmp_path))
    p = tmp_path / "simulate" / "samples.parquet"
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    with pytest.raises(MissingArtifactError, match="modified since the 'simulate' stage"):
        _run("split", _ci(tmp_path))
    adopt(tmp_path, "simulate")  # recorded as it is now (truncated): the parser itself must refuse
    with pytest.raises(MissingArtifactError, match="unreadable or truncated.*simulate"):
        _run("split", _ci(tmp_path))
    (tmp_path / "simulate" / "meta.json").unlink()  # no record at all: refused before reading
    with pytest.raises(MissingArtifactError, match="nothing vouches"):
        _run("split", _ci(tmp_path))


def test_stale_inputs_are_refused(tmp_path):
    _run("simulate", _ci(tmp_path))
    _run("split", _ci(tmp_path))
    _run("simulate", _ci(tmp_path, "seed=1"))  # upstream re-ran: split/ no longer matches it
    with pytest.raises(MissingArtifactError, match=r"stale \(simulate/samples.parquet changed"):
        _run("search", _ci(tmp_path, "search.hidden=[2]", "search.seeds=1"))
    _run("split", _ci(tmp_path, "seed=1"))
    _run("search", _ci(tmp_path, "seed=1", "search.hidden=[2]", "search.seeds=1", "search.epochs=5"))


def test_sigkill_mid_stage_leaves_no_corrupt_artifact(tmp_path):
    _run("simulate", _ci(tmp_path))
    _run("split", _ci(tmp_path))
    args = [
        sys.executable,
        "-m",
        "stages.search",
        f"paths.data_dir={tmp_path}",
        "scale=ci",
        "search.n_jobs=1",
        f"hydra.run.dir={tmp_path}/h",
    ]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for delay in (2.0, 4.0):
        proc = subprocess.Popen(
            args, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        for f in (tmp_path / "search").glob("*") if (tmp_path / "search").exists() else []:
            if f.suffix == ".parquet" and not f.name.startswith("."):
                pd.read_parquet(f)  # whatever is there is complete
    r = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(pd.read_parquet(tmp_path / "search" / "results.parquet")) == 12
    _run("train", _ci(tmp_path))  # the re-run's outputs are accepted downstream


# Small signed numbers often (the boundary cases), then anything a YAML scalar can be.
scalar = st.one_of(
    st.floats(-100, 100),
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10, 10**6),
    st.text(max_size=4),
    st.none(),
    st.booleans(),
)
pairs = st.lists(st.one_of(st.lists(scalar, min_size=0, max_size=3), scalar), max_size=4)


SCENARIO_FIELDS = {
    "name": st.text(max_size=5),
    "duration_s": scalar,
    "vref_v": pairs,
    "load_ohm": pairs,
    "vin_v": pairs,
    "plant": st.one_of(
        scalar, st.dictionaries(st.sampled_from(["l_h", "c_f", "rl_ohm", "x"]), scalar, max_size=3)
    ),
    "initial": st.one_of(scalar, st.dictionaries(st.sampled_from(["vc_v", "il_a"]), scalar, max_size=2)),
    "noise": st.dictionaries(st.sampled_from(["vc_v", "il_a"]), scalar, max_size=2),
    "delay_periods": scalar,
    "random_load": st.one_of(
        scalar, st.dictionaries(st.sampled_from(["levels", "p_min_w", "p_max_w"]), scalar)
    ),
}
VALID_SCENARIO = {
    "name": "ok",
    "duration_s": 0.1,
    "vref_v": [[0.0, 95.0]],
    "load_ohm": [[0.0, 20.0], [0.05, 10.0]],
    "vin_v": [[0.0, 70.0]],
    "plant": {"l_h": 0.012},
    "initial": {"vc_v": 70.0, "il_a": 0.0},
    "noise": {"vc_v": 0.1},
    "delay_periods": 1,
}


# Random files, and a valid file with one key replaced by a random value (so that a bad value that
# slips through is seen: the rest of the file is valid, and the file is then accepted).
scenario_files = st.one_of(
    st.fixed_dictionaries({}, optional=SCENARIO_FIELDS),
    st.sampled_from(sorted(SCENARIO_FIELDS)).flatmap(
        lambda k: SCENARIO_FIELDS[k].map(lambda v, k=k: {**VALID_SCENARIO, k: v})
    ),
)


@settings(max_examples=400, deadline=None)
@given(scenario_files)
def test_scenario_files_never_traceback(raw):
    """A random scenario file is refused with one line, or what it parsed to is a valid scenario."""
    try:
        sc = parse_scenario(raw)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    # Accepted: then it must really be valid (no silent acceptance of a bad value).
    assert math.isfinite(sc.duration_s) and sc.duration_s > 0
    for steps in (sc.vref_v, sc.load_ohm, sc.vin_v):
        t = np.asarray(steps.time_s, dtype=float)
        v = np.asarray(steps.value, dtype=float)
        assert t[0] == 0.0 and np.all(np.diff(t) > 0) and np.all(t < sc.duration_s)
        assert np.all(v > 0) and not np.any(np.isnan(v))
    assert np.all(np.isfinite(sc.vref_v.value)) and np.all(np.isfinite(sc.vin_v.value))
    for k, x in sc.plant.items():
        assert k in ("l_h", "c_f", "rl_ohm") and math.isfinite(x) and (x >= 0 if k == "rl_ohm" else x > 0)
    assert all(math.isfinite(x) and x >= 0 for x in sc.noise.values())
    assert isinstance(sc.delay_periods, int) and sc.delay_periods >= 0


def _real(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _integer(v):
    return isinstance(v, int) and not isinstance(v, bool)


def _closest_events(scenario_dir) -> float:
    """The shortest time between two events (or the start or end) of any shipped scenario."""
    import yaml

    gaps = []
    for f in sorted(scenario_dir.glob("*.yaml")):
        raw = yaml.safe_load(f.read_text())
        times = {0.0, raw["duration_s"]}
        for k in ("vref_v", "load_ohm", "vin_v", "load_a", "load_w"):
            times |= {p[0] for p in raw.get(k) or []}
        times |= {p[0] for p in (raw.get("source") or {}).get("irradiance") or []}
        if "random_load" in raw:
            n = raw["random_load"]["levels"]
            times |= {raw["duration_s"] * j / n for j in range(n)}
        t = sorted(times)
        gaps += [b - a for a, b in zip(t, t[1:])]
    return min(gaps)


# A switching period must fit between the closest events of the scenarios validated (0.1 s: 10 Hz).
FS_MIN = 1.0 / _closest_events(ROOT / "conf" / "scenario")

# What each key accepts, written independently of the schema (the paper scenarios have Vref 95 V).
ORACLE = {
    "plant.l_h": lambda v: _real(v) and v > 0,
    "plant.c_f": lambda v: _real(v) and v > 0,
    "plant.fs_hz": lambda v: _real(v) and FS_MIN <= v <= 1e6,
    "plant.rl_ohm": lambda v: _real(v) and 0 <= v <= 1000,
    "plant.vin_v": lambda v: _real(v) and 0 < v < 95,  # the training scenario: Vref 95 V above Vin
    "split.train": lambda v: _real(v) and abs(v - 0.6) < 1e-9,
    "split.test": lambda v: _real(v) and abs(v - 0.2) < 1e-9,
    "expert.horizon": lambda v: _integer(v) and 1 <= v <= 10,
    "expert.k_a_per_v": lambda v: _real(v) and v > 0,
    "search.seeds": lambda v: _integer(v) and v >= 1,
    "train.restarts": lambda v: _integer(v) and v >= 1,
    "controllers.fixed_duty.duty": lambda v: _real(v) and 0 <= v <= 1,
    "controllers.pi_tuned.kp_v": lambda v: _real(v) and v > 0,
    "evaluate.band": lambda v: _real(v) and v > 0,
    "seed": lambda v: _integer(v) and v >= 0,
}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    key=st.sampled_from(sorted(ORACLE)),
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-5, 50),
        st.booleans(),
        st.sampled_from(["abc", "null", "0.6", "0.2", "1"]),
    ),
)
def test_config_values_are_accepted_exactly_when_valid(key, value):
    """Every value is either accepted (and valid by the oracle) or refused with one line naming its key."""
    from omegaconf import OmegaConf

    from boostnet.pipeline.runner import validate

    try:
        cfg = make_cfg(f"{key}={value}")
    except Exception:  # noqa: BLE001 - Hydra itself refused the override's syntax (its own message)
        return
    parsed = OmegaConf.select(cfg, key)
    if key == "plant.fs_hz" and _real(parsed) and abs(parsed - FS_MIN) < 1e-6 * FS_MIN:
        return  # a period equal to the closest events' gap, within rounding: either answer is right
    if ORACLE[key](parsed):
        validate(cfg)  # a valid value must not be refused
        return
    with pytest.raises(ConfigError) as err:
        validate(cfg)  # an invalid one must not be accepted
    msg = str(err.value)
    assert "\n" not in msg
    named = key in msg or (key.startswith("split.") and "split.train+split.val+split.test" in msg)
    assert named or (key == "plant.vin_v" and "cannot step down" in msg), msg


VOLATILE = {"timing.json"}  # wall times: measured, so they differ by nature


def _digest(root):
    out = {}
    for f in files_under(root):
        rel = f.relative_to(root).as_posix()
        if f.name in VOLATILE or rel.startswith("reports/"):
            continue
        if rel == "search/results.parquet":
            out[rel] = hashlib.sha256(
                pd.read_parquet(f).drop(columns="fit_time_s").to_csv().encode()
            ).hexdigest()
        elif rel.startswith("train/") and f.name == "metrics.json":
            import json

            d = json.loads(f.read_text())
            d.pop("fit_time_s", None)
            out[rel] = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()
        elif rel == "cost/decision_cost.json":  # the C times per decision: measured, masked by lineage
            import json

            d = json.loads(f.read_text())
            assert d.pop("decision_time")["ns_per_decision"]  # they were measured, and only they differ
            out[rel] = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()
        else:
            out[rel] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def test_two_ci_runs_give_identical_artifacts(tmp_path):
    digests = []
    for j in range(2):
        d = tmp_path / f"run{j}"
        for stage in ("simulate", "split", "search", "train", "evaluate", "cost"):
            # Fewer candidates and one scenario: determinism does not need the whole grid (faster suite)
            _run(stage, _ci(d, *SMALL, "search.progress=false", "evaluate.progress=false"))
        digests.append(_digest(d))
    assert digests[0] == digests[1]
    assert {
        "simulate/samples.parquet",
        "split/train.parquet",
        "search/selected.json",
        "train/br/weights.npz",
        "evaluate/traces.parquet",
        "evaluate/metrics.parquet",
        "cost/decision_cost.json",
        "cost/meta.json",  # byte for byte: its hash of decision_cost.json leaves the times out
    } <= set(digests[0])
    shutil.rmtree(tmp_path)
