"""Bad inputs tried against the stages, and what each one must produce.

Used by tests/test_hardening.py, and by ``python -m tests.bad_inputs`` which runs every case and
prints the README table "bad inputs tried -> what happens" from the stages' actual answers.
"""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

# (stage, overrides, text the one-line error must contain, what is wrong in words)
CASES = [
    ("simulate", ["plant.l_h=-0.01"], "plant.l_h", "negative inductance"),
    ("simulate", ["plant.c_f=0"], "plant.c_f", "zero capacitance"),
    ("simulate", ["plant.fs_hz=-20000"], "plant.fs_hz", "negative switching frequency"),
    ("simulate", ["plant.rl_ohm=-0.1"], "plant.rl_ohm", "negative series resistance"),
    ("simulate", ["plant.vin_v=120"], "cannot step down", "Vin above Vref (a boost cannot step down)"),
    ("simulate", ["simulate.scenario=nonexistent"], "paper_normal", "unknown scenario name"),
    ("simulate", ["simulate.scenario=@unsorted"], "sorted", "scenario file with unsorted step times"),
    ("simulate", ["simulate.scenario=@negload"], "load > 0", "scenario file with a negative load"),
    (
        "simulate",
        ["simulate.scenario=@bomb"],
        "anchors or aliases",
        "scenario file with a YAML alias bomb (9^9 names)",
    ),
    (
        "simulate",
        ["simulate.scenario=@dupkey"],
        "each key appears once",
        "scenario file with a key given twice",
    ),
    ("simulate", ["expert.horizon=12"], "expert.horizon", "MPC horizon outside 1..10"),
    ("simulate", ["expert.cost=energy"], "expert.cost", "unknown MPC cost"),
    ("simulate", ["seed=-3"], "seed", "negative seed"),
    ("split", ["split.train=0.7"], "split.train+split.val+split.test", "split fractions not summing to 1"),
    ("split", ["split.val=1.2", "split.train=-0.2"], "split.", "split fraction outside (0, 1)"),
    ("search", ["search.hidden=[0,3]"], "search.hidden", "hidden size 0"),
    ("train", ["train.hidden=0"], "train.hidden", "hidden size 0"),
    ("train", ["train.models=[br,svm]"], "train.models", "unknown model name"),
    ("evaluate", ["evaluate.controllers=[mpc,bogus]"], "ann_br", "unknown controller name"),
    ("evaluate", ["evaluate.scenarios=[nope]"], "paper_normal", "unknown scenario in the evaluation"),
    ("evaluate", ["controllers.fixed_duty.duty=1.5"], "controllers.fixed_duty.duty", "duty outside [0, 1]"),
    ("simulate", ["+plant.x_h=0.01"], "plant.x_h", "unknown key in a config section (names the known keys)"),
    ("evaluate", ["+evaluate.controler=[mpc]"], "evaluate.controler", "misspelt key added with +"),
    ("simulate", ["seed=4294967296"], "seed", "a seed beyond 31 bits (seed + restart must be a 32-bit seed)"),
    ("simulate", ["plant.vin_v=1" + "0" * 400], "plant.vin_v", "an integer too large for a float"),
    ("simulate", ["simulate.duration_s=1e300"], "simulate.duration_s", "a duration too long to allocate"),
    (
        "report",
        ["+report.tolerances.settle_ms=abc"],
        "report.tolerances.settle_ms",
        "a tolerance that is no number",
    ),
    (
        "report",
        ["+report.tolerances.like_mpc.bogus=[1,2]"],
        "report.tolerances.like_mpc.bogus",
        "an unknown per-metric tolerance",
    ),
    ("split", [], "simulate", "missing input (samples.parquet): names the stage to run"),
    ("search", [], "split", "missing input (split files): names the stage to run"),
    ("evaluate", ["evaluate.controllers=[ann_br]"], "train", "missing trained network: names the stage"),
    ("plots", [], "evaluate", "plot data from an empty data folder: names the stage to run"),
]

SCENARIO_FILES = {
    "@unsorted": "name: bad\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0], [0.05, 10.0], [0.02, 5.0]]\n",
    "@negload": "name: bad\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, -20.0]]\n",
    "@bomb": "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    + "name: *i\nduration_s: 0.1\n",
    "@dupkey": "name: bad\nname: worse\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n",
}


def materialise(overrides: list[str], where: Path) -> list[str]:
    """Replace @name placeholders by paths of scenario files written into ``where``."""
    out = []
    for o in overrides:
        key, _, val = o.partition("=")
        if val in SCENARIO_FILES:
            p = Path(where) / f"{val[1:]}.yaml"
            p.write_text(SCENARIO_FILES[val])
            val = str(p)
        out.append(f"{key}={val}")
    return out


def main() -> int:
    from tests.stagehelp import run_stage

    print("| stage | bad input | command-line overrides | exit | message |")
    print("| --- | --- | --- | --- | --- |")
    for stage, overrides, _, what in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            ov = materialise(overrides, Path(tmp))
            r = run_stage(stage, f"paths.data_dir={tmp}/data", *ov, cwd=tmp)
            msg = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""
            msg = msg.replace(tmp, "<tmp>").replace("|", "\\|")
            # The list of shipped scenario names is long: shown shortened in the table.
            msg = re.sub(r"\['delay', [^\]]*\]", "[...shipped scenario names...]", msg)
            msg = re.sub(r"(\d{12})\d{20,}", lambda m: f"{m.group(1)}...({len(m.group(0))} digits)", msg)
            shown = " ".join(o for o in overrides) or "(none)"
            shown = re.sub(r"(\d{12})\d{20,}", lambda m: f"{m.group(1)}...({len(m.group(0))} digits)", shown)
            print(f"| {stage} | {what} | `{shown}` | {r.returncode} | `{msg}` |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
