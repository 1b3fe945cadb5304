"""Fuzzing scenario files and config overrides from a grammar that labels each case (issue #15).

Every case is a valid input, or a valid one with ONE known-bad mutation, so its label is known by
construction. A case fails the test when it raises anything but a ConfigError (a traceback),
runs past its time budget (a hang), is accepted although invalid, is refused although valid, or
is refused with a message of more than one line.
"""

from __future__ import annotations

import signal
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario, shipped_names

from .conftest import SCENARIO_DIR
from .stagehelp import make_cfg

BUDGET_S = (
    3.0  # CPU seconds per case: most answer in milliseconds; the largest file (10 001 steps) parses in ~1 s
)
HANG_S = 120.0  # wall-clock seconds: only a case that waits (a real hang); a loaded machine never takes that
FS_HZ = 20_000.0
SHIPPED = set(shipped_names(SCENARIO_DIR))


class Hang(Exception):
    pass


@contextmanager
def time_budget(seconds: float, wall_s: float = HANG_S):
    """Raise Hang if the block uses more than ``seconds`` of this process's CPU time (SIGPROF: the
    work itself, which a loaded machine does not inflate), or waits past ``wall_s`` (SIGALRM)."""

    def on_alarm(signum, frame):
        raise Hang(f"no answer within {seconds} CPU s / {wall_s} s")

    old = {sig: signal.signal(sig, on_alarm) for sig in (signal.SIGPROF, signal.SIGALRM)}
    signal.setitimer(signal.ITIMER_PROF, seconds)
    signal.setitimer(signal.ITIMER_REAL, wall_s)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, handler in old.items():
            signal.signal(sig, handler)


def judge(valid: bool, attempt) -> None:
    """Run ``attempt()`` under the budget and hold its outcome against the label."""
    try:
        with time_budget(BUDGET_S):
            attempt()
    except ConfigError as exc:
        assert "\n" not in str(exc) and "\r" not in str(exc), repr(str(exc))
        assert not valid, f"a valid case was refused: {exc}"
        return
    assert valid, "an invalid case was accepted"


# --- Scenario files ---------------------------------------------------------------------------
safe_name = st.from_regex(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,20}", fullmatch=True).filter(
    lambda n: n not in SHIPPED
)


@st.composite
def valid_scenarios(draw) -> dict:
    """A valid scenario: events at least 1 ms apart (20 periods) and 1 ms before the end."""
    duration = draw(st.floats(0.02, 1.0))
    vin = draw(st.floats(50.0, 75.0))
    n = draw(st.integers(0, 4))
    times = sorted(draw(st.sets(st.integers(1, int(duration * 1000) - 1), min_size=n, max_size=n)))
    loads = [draw(st.one_of(st.floats(1.0, 1000.0), st.just(float("inf")))) for _ in range(len(times) + 1)]
    raw = {
        "name": draw(safe_name),
        "duration_s": duration,
        "vref_v": [[0.0, draw(st.floats(vin + 5, 130.0))]],
        "load_ohm": [[t, r] for t, r in zip([0.0, *(t / 1000 for t in times)], loads)],
        "vin_v": [[0.0, vin]],
    }
    if draw(st.booleans()):
        raw["noise"] = {"vc_v": draw(st.floats(0.0, 100.0)), "il_a": draw(st.floats(0.0, 100.0))}
    if draw(st.booleans()):
        raw["description"] = draw(st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=80))
    if draw(st.booleans()):
        raw["plant"] = {"l_h": draw(st.floats(1e-3, 0.1)), "c_f": draw(st.floats(1e-4, 1.0))}
    return raw


def _dump(raw: dict) -> str:
    return yaml.safe_dump(raw, sort_keys=False, allow_unicode=True)


BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    + "name: *i\nduration_s: 0.1\n"
)


# 10 001 load steps (one beyond MAX_EVENTS), written once: dumping them takes longer than parsing.
MANY_STEPS = (
    "name: many\nduration_s: 2.0\nvref_v: [[0.0, 95.0]]\nload_ohm: ["
    + ", ".join(f"[{j * 1e-4:.4f}, 20.0]" for j in range(10_001))
    + "]\n"
)


def _set(key, value):
    return lambda raw: _dump({**raw, key: value})


# One known-bad change each: the file that results is invalid whatever the valid file was.
MUTATIONS = {
    "duration as text": _set("duration_s", "0.5"),
    "duration a boolean": _set("duration_s", True),
    "duration a list": _set("duration_s", [0.5]),
    "duration negative": _set("duration_s", -0.1),
    "negative load": lambda raw: _dump({**raw, "load_ohm": [[0.0, -5.0]]}),
    "unsorted times": lambda raw: _dump({**raw, "load_ohm": [[0.0, 20.0], [0.01, 10.0], [0.005, 5.0]]}),
    "too many steps": lambda raw: MANY_STEPS,
    "huge random levels": lambda raw: _dump(
        {k: v for k, v in raw.items() if k != "load_ohm"} | {"random_load": {"levels": 10**8}}
    ),
    "random levels closer than a period": lambda raw: _dump(
        {k: v for k, v in raw.items() if k != "load_ohm"}
        | {"duration_s": 0.1, "random_load": {"levels": 5000}}
    ),
    "events closer than a period": lambda raw: _dump(
        {**raw, "duration_s": 0.1, "load_ohm": [[0.0, 20.0], [0.05, 10.0], [0.05002, 5.0]]}
    ),
    "alias": lambda raw: (
        "x: &v 0.1\n" + _dump(raw).replace(f"duration_s: {raw['duration_s']!r}", "duration_s: *v")
    ),
    "alias bomb": lambda raw: BOMB,
    "duplicate key": lambda raw: _dump(raw) + f"name: {raw['name']}x\n",
    "unknown key": _set("duraton_s", 0.5),
    "name with markup": _set("name", "<script>x</script>"),
    "name with a pipe": _set("name", "a|b"),
    "name with a line break": _set("name", "a\nb"),
    "name a list": _set("name", ["a", "b"]),
    "name a mapping": _set("name", {"a": 1}),
    "description with a carriage return": _set("description", "ok\rforged"),
    "description too long": _set("description", "x" * 501),
    "noise beyond 100 V": _set("noise", {"vc_v": 1e200}),
    "noise a boolean": _set("noise", {"il_a": True}),
    "shipped name, other content": _set("name", "paper_normal"),
    "binary bytes": lambda raw: b"\xff\xfe\x00" + _dump(raw).encode(),
    "invalid UTF-8": lambda raw: _dump(raw).encode() + b"description: \xc3\x28\n",
}


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw=valid_scenarios(), mutation=st.one_of(st.none(), st.sampled_from(sorted(MUTATIONS))))
def test_scenario_files_are_accepted_exactly_when_valid(raw, mutation):
    text = _dump(raw) if mutation is None else MUTATIONS[mutation](raw)
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "s.yaml"
        (f.write_bytes if isinstance(text, bytes) else f.write_text)(text)
        judge(mutation is None, lambda: load_scenario(str(f), SCENARIO_DIR).check_timing(FS_HZ, str(f)))


def test_the_alias_bomb_is_refused_in_under_a_second(tmp_path):
    f = tmp_path / "bomb.yaml"
    f.write_text(BOMB)
    t0 = time.process_time()  # CPU time: the work, not the machine's load
    with pytest.raises(ConfigError, match="anchors or aliases"):
        load_scenario(str(f), SCENARIO_DIR)
    assert time.process_time() - t0 < 1.0


# --- Config overrides -------------------------------------------------------------------------
# key -> (valid values, invalid values), as Hydra override text. Valid ones stay within what the
# default config can run on a machine with 2 GB (fs: the evaluation's periods x 400 B).
OVERRIDES = {
    "plant.fs_hz": (["10000", "20000", "40000.5"], ["0", "-20000", "2e6", "true", "abc", "nan", "inf"]),
    "search.n_jobs": (["1", "2", "64", "-1"], ["0", "65", "-2", "1000", "true", "1.5"]),
    "dagger.n_jobs": (["1", "64", "-1"], ["0", "-3", "65"]),
    "search.hidden": (["[1]", "[5,10]", "[1,1000]"], ["[0]", "[1001]", "[1,1]", "[]", "true", "[100000000]"]),
    "train.hidden": (["null", "1", "1000"], ["0", "1001", "true", "2.5"]),
    "report.dpi": (["10", "100", "600"], ["9", "601", "100000", "true", "72.5"]),
    "report.decision_grid": (["2", "240", "1000"], ["1", "1001", "1000000", "false"]),
    "report.max_html_bytes": (["100000", "2000000"], ["1", "99999", "0", "true", "-5"]),
    "seed": (["0", "2147483647"], ["-1", "2147483648", "4294967296", "true", "1.0"]),
    # a single name is a one-element list (issue 18)
    "evaluate.controllers": (["[mpc]", "[mpc,pi_tuned]", "mpc"], ["[mpc,mpc]", "[]", "[bogus]", "bogus"]),
    "evaluate.scenarios": (
        ["[paper_normal]", "[noise,delay]", "paper_normal"],
        ["[noise,noise]", "[]", "[nope]", "[paper_normal,conf/scenario/paper_normal.yaml]"],
    ),
    "train.models": (["[br]", "[br,mlp]"], ["[br,br]", "[]", "[svm]"]),
    "simulate.duration_s": (["null", "0.01", "100"], ["0", "-1", "100.5", "1e300", "true"]),
    "paths.data_dir": (["/tmp/boostnet-fuzz-data"], ["''", "null"]),
    "+plant.bogus": ([], ["1"]),
    "+simulate.duraton_s": ([], ["0.5"]),
    "+report.dpii": ([], ["80"]),
}
override_cases = st.sampled_from(sorted(OVERRIDES)).flatmap(
    lambda k: st.one_of(
        *([st.sampled_from(OVERRIDES[k][0]).map(lambda v, k=k: (k, v, True))] if OVERRIDES[k][0] else []),
        st.sampled_from(OVERRIDES[k][1]).map(lambda v, k=k: (k, v, False)),
    )
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=override_cases)
def test_overrides_are_accepted_exactly_when_valid(case):
    from boostnet.pipeline.runner import validate

    key, value, valid = case
    with tempfile.TemporaryDirectory() as tmp:
        # Reports apart from the data (overlapping folders are refused): both in the case's tmp.
        cfg = make_cfg(f"paths.reports_dir={tmp}/reports", f"{key}={value}")
        judge(valid, lambda: validate(cfg))


FIXED = {
    "name": "fixed",
    "duration_s": 0.2,
    "vref_v": [[0.0, 95.0]],
    "load_ohm": [[0.0, 20.0], [0.1, 10.0]],
    "vin_v": [[0.0, 70.0]],
}


@pytest.mark.parametrize("mutation", sorted(MUTATIONS))
def test_each_mutation_is_refused_with_one_line(tmp_path, mutation):
    """Every mutation at least once (the fuzz samples them), on a file valid without it."""
    f = tmp_path / "s.yaml"
    f.write_text(_dump(FIXED))
    judge(True, lambda: load_scenario(str(f), SCENARIO_DIR).check_timing(FS_HZ, str(f)))
    text = MUTATIONS[mutation](FIXED)
    (f.write_bytes if isinstance(text, bytes) else f.write_text)(text)
    judge(False, lambda: load_scenario(str(f), SCENARIO_DIR).check_timing(FS_HZ, str(f)))


def test_the_fuzz_budget_stops_a_busy_loop_by_its_cpu_time_and_ignores_waiting():
    import time

    with pytest.raises(Hang), time_budget(0.2):
        while True:
            pass
    with time_budget(0.2):
        time.sleep(0.4)  # waiting (a loaded machine) uses no CPU time: within the budget
