from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_DIR = ROOT / "conf" / "scenario"
PAPER = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=20000.0, vin_v=70.0)
PAPER_100UF = dict(PAPER, c_f=100e-6)


#: Seconds of work per test file, the heaviest (measured with ``make test TEST_ARGS=--durations=0``
#: on 2 cores at 01b732d). ``make test`` hands files to its workers in this order, heaviest
#: first (``--no-loadscope-reorder``; the rest after, in collection order), so that no long file
#: starts last while the other worker idles. Only the order depends on it, never a result.
HEAVY_FILES = {
    "test_hardening.py": 87,
    "test_engines.py": 63,
    "test_dvc.py": 37,
    "test_bench_smoke.py": 29,
    "test_long.py": 28,
    "test_learning_stages.py": 26,
    "test_pi.py": 25,
    "test_make_guard.py": 24,
    "test_embedded.py": 24,
    "test_pipeline_layer.py": 20,
    "test_mpc_long_c.py": 19,
    "test_report.py": 17,
    "test_stage_simulate.py": 16,
    "test_using.py": 14,
}


def pytest_collection_modifyitems(items):
    """Heaviest files first (:data:`HEAVY_FILES`); a file's tests keep their order and stay together."""
    first = {}
    for k, item in enumerate(items):
        first.setdefault(item.path.name, k)
    order = {id(item): k for k, item in enumerate(items)}
    items.sort(key=lambda it: (-HEAVY_FILES.get(it.path.name, 0), first[it.path.name], order[id(it)]))


@pytest.fixture
def paper_model():
    return dict(PAPER)


@pytest.hookimpl(trylast=True)
def pytest_terminal_summary(terminalreporter):
    """One line at the end: how many tests were skipped and why (grouped by reason), so a plain
    ``make test`` without the ``peers`` extra or a SLURM cluster says what it did not run."""
    skipped = terminalreporter.stats.get("skipped", [])
    if not skipped:
        return
    reasons: dict[str, int] = {}
    for rep in skipped:
        lr = rep.longrepr
        why = lr[2] if isinstance(lr, tuple) and len(lr) == 3 else str(lr)
        why = " ".join(str(why).removeprefix("Skipped: ").split())
        why = why.split(" (")[0].split(";")[0][:80]  # the reason's head: one group per missing thing
        reasons[why] = reasons.get(why, 0) + 1
    parts = ", ".join(f"{n} {why}" for why, n in sorted(reasons.items(), key=lambda kv: -kv[1]))
    hint = " (the Gymnasium tests need: pip install -e '.[peers]')" if "gym" in parts else ""
    terminalreporter.write_line(f"not run: {len(skipped)} skipped: {parts}{hint}")
