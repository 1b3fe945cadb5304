from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_DIR = ROOT / "conf" / "scenario"
PAPER = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=20000.0, vin_v=70.0)
PAPER_100UF = dict(PAPER, c_f=100e-6)


@pytest.fixture
def paper_model():
    return dict(PAPER)
