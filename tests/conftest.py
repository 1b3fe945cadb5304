from pathlib import Path

import pytest
import yaml

from .stagehelp import TINY

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_DIR = ROOT / "conf" / "scenario"
PAPER = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=20000.0, vin_v=70.0)
PAPER_100UF = dict(PAPER, c_f=100e-6)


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


@pytest.fixture
def tiny(tmp_path) -> Path:
    p = tmp_path / "my scenario.yaml"  # a space: the path must survive the Hydra list it is put in
    p.write_text(yaml.safe_dump(TINY, sort_keys=False))
    return p
