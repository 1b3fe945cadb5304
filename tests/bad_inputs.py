"""Bad inputs tried against the stages, and what each one must produce.

Used by tests/test_hardening.py, and by ``python -m tests.bad_inputs`` which runs every case and
prints the table "bad inputs tried -> what happens" of docs/robustness.md from the stages' actual answers.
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
    (
        "simulate",
        ["plant.rl_ohm=1e300"],
        "plant.rl_ohm",
        "a series resistance of 1e300 ohm (once numpy warnings and NaN)",
    ),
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
        ["simulate.scenario=@deep"],
        "nested at most",
        "scenario file of 400 nested brackets (800 bytes; once a RecursionError)",
    ),
    (
        "simulate",
        ["simulate.scenario=@hugepower"],
        "random_load.p_max_w",
        "random_load.p_max_w of 10**400 W (once an OverflowError)",
    ),
    (
        "simulate",
        ["dataset=general", "dataset.duration_s=1" + "0" * 400],
        "dataset.duration_s",
        "a duration of 10**400 s (once an OverflowError)",
    ),
    (
        "simulate",
        ["hydra.sweeper.params={a:1}"],
        "do not compose",
        "Hydra's own sweeper settings given a mapping (once a traceback)",
    ),
    (
        "simulate",
        ["simulate.scenario=@hugeplant"],
        "plant.l_scale",
        "scenario plant l_scale, c_scale 1e300 (once overflow warnings)",
    ),
    (
        "simulate",
        ["simulate.scenario=@hugepv"],
        "source.pv_iv",
        "PV curve to 1e308 A (once a divide warning)",
    ),
    (
        "simulate",
        ["simulate.scenario=@dupkey"],
        "each key appears once",
        "scenario file with a key given twice",
    ),
    ("simulate", ["expert.horizon=12"], "expert.horizon", "MPC horizon outside 1..10"),
    ("simulate", ["expert.cost=energy"], "expert.cost", "unknown MPC cost"),
    ("simulate", ["expert.cost=voltage"], "expert.blocking", "long-horizon cost without its keys"),
    ("simulate", ["expert=mpc_long", "expert.blocking=[0]"], "expert.blocking", "a block of 0 periods"),
    ("simulate", ["expert=mpc_long", "expert.horizon=15"], "expert.horizon", "long MPC horizon over 14"),
    ("simulate", ["expert=mpc_long", "expert.w_v=0"], "expert.w_v", "long MPC cost without a tracking term"),
    ("simulate", ["expert=mpc_long", "expert.search=beam"], "expert.search", "unknown long MPC search"),
    (
        "evaluate",
        ["evaluate.literal_horizons=[0]"],
        "evaluate.literal_horizons",
        "eq. (6) check at horizon 0",
    ),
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
        ["report.tolerances.settle_ms=abc"],
        "report.tolerances.settle_ms",
        "a tolerance that is no number",
    ),
    (
        "search",
        ["imitation.margins.sse_v=-0.1"],
        "imitation.margins.sse_v",
        "a negative closed-loop margin",
    ),
    ("split", ["split.method=shuffled"], "split.method", "unknown split method"),
    ("search", ["models.br.min_grad_on=F"], "models.br.min_grad_on", "unknown min_grad quantity"),
    ("split", [], "simulate", "missing input (samples.parquet): names the stage to run"),
    ("search", [], "split", "missing input (split files): names the stage to run"),
    ("evaluate", ["evaluate.controllers=[ann_br]"], "train", "missing trained network: names the stage"),
    ("plots", [], "evaluate", "plot data from an empty data folder: names the stage to run"),
    # Sizes that allocate: refused before any work, the limit named.
    ("simulate", ["plant.fs_hz=1e9"], "plant.fs_hz", "a switching frequency above 1 MHz"),
    (
        "simulate",
        ["simulate.duration_s=100", "plant.fs_hz=100000"],
        "switching periods per run",
        "more periods than one run may allocate (2 M)",
    ),
    (
        "simulate",
        ["plant.fs_hz=5"],
        "one switching period apart",
        "a period longer than the gap between events",
    ),
    ("search", ["search.hidden=[100000000]"], "search.hidden", "a hidden size beyond 1000 neurons"),
    ("search", ["search.n_jobs=1000"], "search.n_jobs", "1000 worker processes"),
    ("report", ["report.dpi=100000"], "report.dpi", "figures at 100 000 dpi (pixels beyond the cap)"),
    ("report", ["report.decision_grid=1000000"], "report.decision_grid", "a 10^12-point decision map"),
    ("report", ["report.max_html_bytes=1"], "report.max_html_bytes", "an HTML budget no report can meet"),
    ("simulate", ["simulate.scenario=@manysteps"], "at most 10000", "scenario file with 10 001 load steps"),
    ("simulate", ["simulate.scenario=@closeevents"], "one switching period apart", "two events 10 us apart"),
    ("simulate", ["simulate.scenario=@noise"], "noise.vc_v", "measurement noise of 1e200 V"),
    # Silent acceptance: refused.
    ("evaluate", ["evaluate.controllers=[mpc,mpc]"], "distinct", "a controller listed twice"),
    ("evaluate", ["evaluate.scenarios=[noise,noise]"], "distinct", "a scenario listed twice"),
    (
        "evaluate",
        ["evaluate.scenarios=[paper_normal,conf/scenario/paper_normal.yaml]"],
        "distinct names",
        "one scenario by its name and by its path",
    ),
    ("train", ["train.models=[br,br]"], "train.models", "a model listed twice"),
    ("evaluate", ["evaluate.scenarios=[]"], "evaluate.scenarios", "no scenario to evaluate"),
    ("evaluate", ["evaluate.controllers=[]"], "evaluate.controllers", "no controller to evaluate"),
    (
        "simulate",
        ["paths.data_dir="],
        "paths.data_dir",
        "an empty data folder name (would be the project root)",
    ),
    ("simulate", ["paths.data_dir=null"], "paths.data_dir", "a null data folder (would be ./None)"),
    (
        "simulate",
        ["paths.data_dir=@tmp/d", "paths.reports_dir=@tmp/d/reports"],
        "paths.reports_dir",
        "the reports folder inside the data folder",
    ),
    ("simulate", ["simulate.scenario=@boolduration"], "duration_s", "scenario file with duration_s: true"),
    ("simulate", ["simulate.scenario=@listname"], "scenario: name", "scenario file whose name is a list"),
    # Names and text that reach report.md and file names.
    ("simulate", ["simulate.scenario=@script"], "scenario: name", "scenario named with an HTML script tag"),
    (
        "simulate",
        ["simulate.scenario=@pipename"],
        "scenario: name",
        "scenario name with a pipe and a line break",
    ),
    ("simulate", ["simulate.scenario=@ctrldesc"], "control characters", "description with a carriage return"),
    # Identity: a shipped name means the shipped content.
    (
        "evaluate",
        ["evaluate.scenarios=[@impostor]"],
        "reuses the shipped name 'paper_normal'",
        "user file named paper_normal that starts at 90 V",
    ),
    # Tracebacks that are now one line.
    ("simulate", ["simulate.scenario=@binary"], "UTF-8", "binary scenario file"),
    ("simulate", ["paths.data_dir=@negload"], "paths.data_dir", "data folder that is a file"),
    ("simulate", ["paths.data_dir=@loop"], "symlink loop", "data folder that is a symlink loop"),
    # Hydra's composition errors, once several lines and exit 1 (issue 18).
    (
        "evaluate",
        ["evaluate.controler=[mpc]"],
        "did you mean evaluate.controllers?",
        "a mistyped key (Hydra)",
    ),
    (
        "simulate",
        ["plant=paper_1uF"],
        "plant=paper_1uF is not allowed: expected one of",
        "an unknown plant preset",
    ),
    ("simulate", ["seed=1,2"], "expected one value", "a sweep (a,b) without -m"),
    (
        "simulate",
        ["simulate.scenario=@bothplant"],
        "either plant.c_f",
        "scenario with c_f and c_scale at once",
    ),
    # DC-microgrid loads and sources (issue 20).
    ("simulate", ["simulate.scenario=@negpower"], "load_w=-500.0", "a negative constant power"),
    ("simulate", ["simulate.scenario=@nocutout"], "load_cutout_v", "a CPL without an undervoltage cut-out"),
    ("simulate", ["simulate.scenario=@cutout0"], "load_cutout_v=0", "a CPL with a cut-out at 0 V"),
    ("simulate", ["simulate.scenario=@pvrising"], "a monotone curve", "a PV curve whose voltage rises"),
    (
        "simulate",
        ["simulate.scenario=@pvcurrents"],
        "currents strictly increasing",
        "a PV curve with unsorted currents",
    ),
    ("simulate", ["simulate.scenario=@pvvin"], "no vin_v beside", "a PV curve and a vin_v at once"),
    ("simulate", ["simulate.scenario=@negsource"], "source.r_ohm", "a negative source resistance"),
]

_BODY = "name: bad\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\n"
SCENARIO_FILES = {
    "@unsorted": "name: bad\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0], [0.05, 10.0], [0.02, 5.0]]\n",
    "@negload": "name: bad\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, -20.0]]\n",
    "@bomb": "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    + "name: *i\nduration_s: 0.1\n",
    "@deep": "[" * 400 + "]" * 400 + "\n",
    "@hugepower": _BODY + "random_load: {p_max_w: 1" + "0" * 400 + "}\n",
    "@hugeplant": _BODY + "load_ohm: [[0.0, 20.0]]\nplant: {l_scale: 1.0e+300, c_scale: 1.0e+300}\n",
    "@hugepv": _BODY + "load_ohm: [[0.0, 20.0]]\nsource: {pv_iv: [[0.0, 70.0], [1.0e+308, 0.0]]}\n",
    "@dupkey": "name: bad\nname: worse\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n",
    "@manysteps": "name: bad\nduration_s: 0.2\nvref_v: [[0.0, 95.0]]\nload_ohm: ["
    + ", ".join(f"[{j * 1e-5:.5f}, 20.0]" for j in range(10_001))
    + "]\n",
    "@closeevents": _BODY + "load_ohm: [[0.0, 20.0], [0.05, 10.0], [0.05001, 5.0]]\n",
    "@noise": _BODY + "load_ohm: [[0.0, 20.0]]\nnoise: {vc_v: 1.0e+200}\n",
    "@bothplant": _BODY + "load_ohm: [[0.0, 20.0]]\nplant: {c_f: 0.1, c_scale: 1.2}\n",
    "@boolduration": "name: bad\nduration_s: true\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n",
    "@listname": "name: [a, b]\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n",
    "@script": "name: <script>alert(1)</script>\n" + _BODY.split("\n", 1)[1] + "load_ohm: [[0.0, 20.0]]\n",
    "@pipename": 'name: "a|b\\nc"\n' + _BODY.split("\n", 1)[1] + "load_ohm: [[0.0, 20.0]]\n",
    "@ctrldesc": _BODY + 'load_ohm: [[0.0, 20.0]]\ndescription: "fine\\rforged"\n',
    "@impostor": "name: paper_normal\nduration_s: 0.8\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n"
    + "vin_v: [[0.0, 70.0]]\ninitial: {vc_v: 90.0, il_a: 0.0}\n",
    "@binary": b"\x89PNG\r\n\x1a\n\x00\xff\xfe binary",
    "@negpower": _BODY + "load_w: [[0.0, -500.0]]\nload_cutout_v: 50.0\n",
    "@nocutout": _BODY + "load_w: [[0.0, 500.0]]\n",
    "@cutout0": _BODY + "load_w: [[0.0, 500.0]]\nload_cutout_v: 0\n",
    "@pvrising": _BODY
    + "load_ohm: [[0.0, 20.0]]\nsource: {pv_iv: [[0.0, 85.0], [6.0, 88.0], [10.0, 0.0]]}\n",
    "@pvcurrents": _BODY
    + "load_ohm: [[0.0, 20.0]]\nsource: {pv_iv: [[0.0, 85.0], [8.0, 80.0], [6.0, 0.0]]}\n",
    "@pvvin": _BODY
    + "load_ohm: [[0.0, 20.0]]\nvin_v: [[0.0, 60.0]]\nsource: {pv_iv: [[0.0, 85.0], [10.0, 0.0]]}\n",
    "@negsource": _BODY + "load_ohm: [[0.0, 20.0]]\nsource: {r_ohm: -0.5}\n",
}


def materialise(overrides: list[str], where: Path) -> list[str]:
    """Replace @name placeholders by paths of scenario files written into ``where`` (also inside
    a list: ``[@impostor]``), ``@tmp`` by ``where`` and ``@loop`` by a symlink pointing to itself."""

    def one(val: str) -> str:
        if val in SCENARIO_FILES:
            p = Path(where) / f"{val[1:]}.yaml"
            text = SCENARIO_FILES[val]
            (p.write_bytes if isinstance(text, bytes) else p.write_text)(text)
            return str(p)
        if val == "@loop":
            p = Path(where) / "loop"
            if not p.is_symlink():
                p.symlink_to(p)
            return str(p)
        return val.replace("@tmp", str(where), 1) if val.startswith("@tmp") else val

    out = []
    for o in overrides:
        key, _, val = o.partition("=")
        if val.startswith("[") and val.endswith("]") and "@" in val:
            val = "[" + ",".join(one(v.strip()) for v in val[1:-1].split(",")) + "]"
        else:
            val = one(val)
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
            what, shown = what.replace("|", "\\|"), shown.replace("|", "\\|")  # a "|" would end the cell
            print(f"| {stage} | {what} | `{shown}` | {r.returncode} | `{msg}` |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
