"""The pipeline layer's structure: no import cycles, thin stage entries, light imports, layers that
only look down, the generated files current, unknown keys refused, multirun jobs isolated."""

from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from boostnet.errors import ConfigError

from .stagehelp import ROOT, is_fifo, make_cfg, make_fifo

ENV = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PYTHONPATH=str(ROOT))


# --- Import graph (parsed, never executed; function-level imports included) ------------------------
def module_files(root: Path, packages=("boostnet", "stages")) -> dict[str, Path]:
    mods = {}
    for pkg in packages:
        for f in (root / pkg).rglob("*.py"):
            rel = f.relative_to(root).with_suffix("")
            mods[".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)] = f
    return mods


_MODULE_STRING = re.compile(r"^((?:boostnet|stages)(?:\.\w+)+)(?::\w+)?$")


def import_graph(root: Path, packages=("boostnet", "stages"), strings: bool = True) -> dict[str, set[str]]:
    """module -> the project modules it imports anywhere in its body (a package's __init__ included).

    ``strings``: a string constant that names a project module (``"boostnet.report.collect"``, or
    ``"module:function"`` as importlib and Hydra's ``_target_`` take it) counts as an import too."""
    mods = module_files(root, packages)
    graph = {}
    for name, f in mods.items():
        is_pkg = f.name == "__init__.py"
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                if node.level:
                    base = base[: len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            elif strings and isinstance(node, ast.Constant) and isinstance(node.value, str):
                m = _MODULE_STRING.match(node.value)
                if m and m.group(1) in mods:
                    targets = [m.group(1)]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t:
                    deps.add(t)
                    parts = t.split(".")  # importing a.b.c runs a/__init__ and a/b/__init__ first
                    deps.update(
                        ".".join(parts[:k]) for k in range(1, len(parts)) if ".".join(parts[:k]) in mods
                    )
        graph[name] = {
            d for d in deps if d != name and not d.startswith(name + ".") and not name.startswith(d + ".")
        }
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected groups of more than one module (iterative Tarjan)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = counter
                counter += 1
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph.get(w, ())))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def test_the_cycle_finder_finds_a_function_level_cycle(tmp_path):
    pkg = tmp_path / "boostnet"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def late():\n    from boostnet.a import x\n")
    (pkg / "c.py").write_text("import boostnet.a\n")
    assert cycles(import_graph(tmp_path, ("boostnet",))) == [["boostnet.a", "boostnet.b"]]


def test_no_import_cycles_among_project_modules():
    assert cycles(project_graph()) == []
    assert (
        cycles(import_graph(ROOT, ("boostnet", "stages", "bench"), strings=False)) == []
    )  # bench.run <-> a section


# Layers that only look down: core <- learning <- pipeline <- report / export <- commands <- stages.
# Every module is in one (a new module must be placed here); string imports count.
CORE = (
    "boostnet.plant",
    "boostnet.scenario",
    "boostnet.controllers",
    "boostnet.simulation",
    "boostnet.metrics",
    "boostnet.imitation",
    "boostnet.errors",
    "boostnet.constraints",
    "boostnet.artifact_io",
    "boostnet.dataset",
    "boostnet.tuning",
    "boostnet.network",
    "boostnet.text",
    "boostnet.ngspice",
    "boostnet.decision_cost",
    "boostnet.envs",
    "boostnet.dcbus",
)
# The user-facing commands and the trial API: above the pipeline, report and export they drive.
COMMANDS = ("boostnet.bus", "boostnet.trial", "boostnet.try", "boostnet.trycmd")
ABOVE = {
    "core": (
        "boostnet.learning",
        "boostnet.pipeline",
        "boostnet.report",
        "boostnet.export",
        *COMMANDS,
        "stages",
    ),
    "boostnet.learning": ("boostnet.pipeline", "boostnet.report", "boostnet.export", *COMMANDS, "stages"),
    "boostnet.pipeline": ("boostnet.report", "boostnet.export", *COMMANDS, "stages"),
    "boostnet.report": (*COMMANDS, "stages"),
    "boostnet.export": (*COMMANDS, "stages"),
    "commands": ("stages",),
    "stages": (),
}
# The one sanctioned upward reference: the stage graph names each stage's body by string
# (``graph.STAGES``), and the runner resolves it when a stage entry asks for it.
STAGE_BODIES = "boostnet.pipeline.graph"


def _layer(mod: str) -> str | None:
    if mod == "boostnet":
        return "package"
    if mod.startswith(CORE):
        return "core"
    if mod in COMMANDS:
        return "commands"
    return next((p for p in ABOVE if p != "core" and (mod == p or mod.startswith(p + "."))), None)


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for mod, deps in graph.items():
        layer = _layer(mod)
        if layer is None:
            bad.append(f"{mod}: in no layer")
        elif layer != "package":
            above = ABOVE[layer]
            bad += [f"{mod} -> {d}" for d in sorted(deps) if d.startswith(above) and d != mod]
    return bad


def project_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """The import graph with string imports, less the stage graph's own body strings."""
    graph = import_graph(root)
    if STAGE_BODIES in graph:
        graph[STAGE_BODIES] = import_graph(root, strings=False)[STAGE_BODIES]
    return graph


def test_layers_only_look_down():
    assert upward_imports(project_graph()) == []


def test_the_layer_test_fails_on_a_planted_upward_import_and_a_string_import(tmp_path):
    import shutil

    for pkg in ("boostnet", "stages"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    assert upward_imports(project_graph(tmp_path)) == []  # the copy is clean
    plant = tmp_path / "boostnet" / "plant.py"
    plant.write_text(plant.read_text() + "\n\ndef _late():\n    from boostnet.pipeline import paths\n")
    metrics = tmp_path / "boostnet" / "metrics.py"
    metrics.write_text(metrics.read_text() + '\n\n_LATE = "boostnet.report.collect:run"\n')
    (tmp_path / "boostnet" / "newmod.py").write_text("")
    bad = upward_imports(project_graph(tmp_path))
    assert "boostnet.plant -> boostnet.pipeline.paths" in bad  # a function-level import
    assert "boostnet.metrics -> boostnet.report.collect" in bad  # a string import
    assert "boostnet.newmod: in no layer" in bad


# --- Stage entries -------------------------------------------------------------------------------
def _code_lines(f: Path) -> int:
    return sum(1 for ln in f.read_text().splitlines() if ln.strip() and not ln.strip().startswith("#"))


def test_stage_entries_are_thin_and_import_no_other_stage():
    entries = sorted(p for p in (ROOT / "stages").glob("*.py") if p.name != "__init__.py")
    assert len(entries) >= 9
    graph = import_graph(ROOT)
    for f in entries:
        assert _code_lines(f) <= 30, f
        mod = f"stages.{f.stem}"
        assert not [d for d in graph[mod] if d.startswith("stages")], f"{mod} imports {graph[mod]}"


def test_every_declared_stage_has_an_entry_and_a_body():
    from boostnet.pipeline.graph import STAGES
    from boostnet.pipeline.runner import body

    for name in STAGES:
        assert (ROOT / "stages" / f"{name}.py").is_file(), name
        assert callable(body(name)), name


@pytest.mark.parametrize(
    "modules",
    [
        "stages.split, boostnet.pipeline.split, boostnet.pipeline.runner",
        # Only the stages that train a network need torch: not even the ones that run one.
        "boostnet.pipeline.simulate, boostnet.pipeline.evaluate, boostnet.report.stage, boostnet.export.stage",
    ],
)
def test_stages_that_train_nothing_import_no_torch_or_sklearn(modules):
    code = (
        f"import sys, {modules}; "
        "heavy = [m for m in ('torch', 'sklearn') if m in sys.modules]; print(heavy); sys.exit(1 if heavy else 0)"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stdout + r.stderr


# --- Generated files -------------------------------------------------------------------------------
def test_generated_files_equal_the_committed_ones():
    from boostnet.pipeline.graph import GENERATED

    for name, make_text in GENERATED.items():
        assert (ROOT / name).read_text() == make_text(), (
            f"{name} is stale: run python -m boostnet.pipeline.graph"
        )


def test_sweep_seeding_follows_the_graph():
    from boostnet.pipeline.seeding import UPSTREAM

    assert UPSTREAM["split"] == ("simulate",)
    assert UPSTREAM["train"] == ("simulate", "split", "search")
    assert UPSTREAM["evaluate"] == ("simulate", "split", "search", "train", "dagger")
    assert UPSTREAM["export"] == ("simulate", "split", "search", "train")
    assert set(UPSTREAM["report"]) == {"simulate", "split", "search", "train", "dagger", "evaluate", "cost"}


# --- Settings --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "override, key",
    [
        ("+bogus=1", "bogus"),
        ("+plant.x_h=1", "plant.x_h"),
        ("+evaluate.controler=[mpc]", "evaluate.controler"),
        ("+controllers.pi_tuned.kd=1.0", "controllers.pi_tuned.kd"),
        ("+report.colour=red", "report.colour"),
        ("+dagger.round=2", "dagger.round"),
    ],
)
def test_unknown_keys_are_refused_with_the_known_ones(override, key):
    from boostnet.errors import ConfigError
    from boostnet.pipeline.settings import load

    with pytest.raises(ConfigError) as err:
        load(make_cfg(override))
    msg = str(err.value)
    assert msg.startswith(f"{key}=") and "known key" in msg and "\n" not in msg


def test_the_shipped_configs_pass_the_schema():
    from boostnet.pipeline.settings import load

    for ov in (
        [],
        ["scale=ci"],
        ["plant=paper_100uF"],
        ["expert=paper_literal"],
        ["dataset=general"],
        ["+sweep=mismatch"],
    ):
        s = load(make_cfg(*ov) if "+sweep=mismatch" not in ov else _sweep_cfg())
        assert s.plant.vin_v > 0


def _sweep_cfg():
    """``+sweep=mismatch`` composed, with the job folder (a Hydra runtime value) filled in."""
    import json

    from omegaconf import OmegaConf

    raw = json.dumps(OmegaConf.to_container(make_cfg("+sweep=mismatch"), resolve=False))
    return OmegaConf.create(json.loads(raw.replace("${hydra:runtime.output_dir}", "/tmp/job")))


# --- Multirun isolation ----------------------------------------------------------------------------
def _tree_digest(path: Path) -> dict:
    return {
        p.relative_to(path).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(path.rglob("*"))
        if p.is_file()
    }


def test_a_two_job_multirun_without_sweep_paths_is_refused_and_writes_nothing(tmp_path):
    data = tmp_path / "data"
    (data / "simulate").mkdir(parents=True)
    (data / "simulate" / "samples.parquet").write_bytes(b"a user's results")
    before = _tree_digest(tmp_path)
    r = _stage_multirun(
        "split",
        "seed=1,2",
        "hydra/launcher=joblib",
        f"paths.data_dir={data}",
        f"paths.reports_dir={tmp_path / 'reports'}",
        f"hydra.sweep.dir={tmp_path / 'ms'}",
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stdout + r.stderr
    assert len(lines) == 1 and lines[0].startswith("error: paths.data_dir=") and "paths=sweep" in lines[0], (
        r.stderr
    )
    assert _tree_digest(tmp_path) == before  # no job ran: the folder it was pointed at is untouched


def test_per_job_folders_are_not_refused():
    from omegaconf import OmegaConf

    from boostnet.pipeline.callbacks import shared_folders

    base = {
        "paths": {"data_dir": "data", "reports_dir": "reports"},
        "hydra": {"overrides": {"task": ["seed=1,2"]}},
    }
    assert shared_folders(OmegaConf.create(base)) == ["paths.data_dir=data", "paths.reports_dir=reports"]
    one_job = {**base, "hydra": {"overrides": {"task": ["seed=1", "evaluate.controllers=[mpc,pi_tuned]"]}}}
    assert shared_folders(OmegaConf.create(one_job)) == []  # a list value is not a sweep
    per_job = {
        "paths": {
            "data_dir": "${hydra:runtime.output_dir}/data",
            "reports_dir": "${hydra:runtime.output_dir}/r",
        },
        "hydra": {"overrides": {"task": ["seed=1,2"]}},
    }
    assert shared_folders(OmegaConf.create(per_job)) == []
    swept = {
        "paths": {"data_dir": "d", "reports_dir": "r"},
        "hydra": {"overrides": {"task": ["paths.data_dir=a,b", "paths.reports_dir=x,y"]}},
    }
    assert shared_folders(OmegaConf.create(swept)) == []


def test_bad_input_errors_survive_pickling():
    """A ConfigError raised in a joblib worker reaches the stage as itself (not BrokenProcessPool)."""
    import pickle

    from boostnet.errors import ConfigError, MissingArtifactError

    for err in (
        ConfigError("hidden", 0, "an integer >= 1"),
        MissingArtifactError("/d/split/train.parquet", "split"),
    ):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)


def test_a_worker_error_reaches_the_caller_with_its_line():
    from boostnet.errors import ConfigError
    from boostnet.learning.search import fan_out

    with pytest.raises(ConfigError, match="^hidden=0 is not allowed"):
        fan_out(_raise_config_error, [(0,), (1,)], n_jobs=2)


def _raise_config_error(h):
    from boostnet.errors import ConfigError

    if h == 0:
        raise ConfigError("hidden", h, "an integer >= 1")
    return h


def _stage_multirun(stage: str, *overrides: str) -> subprocess.CompletedProcess:
    """``python -m stages.<stage> -m <overrides>`` as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", f"stages.{stage}", "-m", *overrides],
        cwd=ROOT,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _multirun(tmp_path, *overrides):
    return _stage_multirun(
        "simulate",
        "scale=ci",
        "simulate.duration_s=0.01",
        "simulate.progress=false",
        f"hydra.sweep.dir={tmp_path / 'ms'}",
        *overrides,
    )


def test_jobs_that_resolve_to_one_folder_are_refused_as_they_start(tmp_path):
    """Per-job by configuration but not in fact (a fixed subdir): the second job is refused, one line."""
    r = _multirun(tmp_path, "paths=sweep", "hydra.sweep.subdir=same", "seed=1,2")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "warn" not in ln.lower()]
    assert r.returncode == 2 and lines[-1].startswith("error: paths.data_dir="), r.stderr
    assert "another job of this multirun" in lines[-1]
    meta = json.loads((tmp_path / "ms" / "same" / "data" / "simulate" / "meta.json").read_text())
    assert meta["seed"] == 1  # the first job's results, not overwritten by the second


def test_per_job_interpolations_and_one_job_multiruns_run(tmp_path):
    r = _multirun(
        tmp_path,
        f"paths.data_dir={tmp_path}/d_${{seed}}",
        f"paths.reports_dir={tmp_path}/r_${{seed}}",
        "seed=1,2",
    )
    assert r.returncode == 0, r.stderr
    assert all((tmp_path / f"d_{s}" / "simulate" / "samples.parquet").is_file() for s in (1, 2))
    assert _multirun(tmp_path, "seed=3", f"paths.data_dir={tmp_path}/one").returncode == 0


def test_job_folder_names_too_long_are_refused_before_any_job(tmp_path):
    many = (
        "["
        + ",".join(
            [
                "paper_normal",
                "paper_load_disconnect",
                "paper_load_double",
                "light_load_dcm",
                "full_load",
                "vin_sag",
                "vref_step",
                "noise",
                "mismatch_plus20",
                "mismatch_minus20",
            ]
        )
        + "]"
    )
    r = _multirun(
        tmp_path,
        "paths=sweep",
        f"evaluate.scenarios={many}",
        "evaluate.controllers=[mpc,ann_br,pi_tuned]",
        "seed=1,2",
    )
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith("error: hydra.sweep.subdir="), (
        r.stderr
    )
    assert (
        "Traceback" not in r.stderr
        and not (tmp_path / "ms").exists()
        or not any((tmp_path / "ms").rglob("*.parquet"))
    )


# --- Complexity ratchet -----------------------------------------------------------------------------
COMPLEXITY_LIST = ROOT / "tools" / "complexity.txt"
COMPLEXITY_MAX_ENTRIES = 9  # 12 when the rule was turned on; lowered as entries are fixed


def _complexity_offenders() -> dict[str, int]:
    """path::function -> complexity of every function over the limit, noqa comments ignored."""
    ruff = Path(sys.executable).with_name("ruff")
    r = subprocess.run(
        [str(ruff), "check", "--select", "C901", "--ignore-noqa", "--output-format", "concise", "."],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    pat = re.compile(r"^(.+?):\d+:\d+: C901 `(\w+)` is too complex \((\d+) > \d+\)")
    return {f"{m[1]}::{m[2]}": int(m[3]) for m in map(pat.match, r.stdout.splitlines()) if m}


def test_complexity_offenders_only_shrink():
    if not Path(sys.executable).with_name("ruff").exists():
        pytest.skip("ruff is not installed beside this python (pip install -e '.[dev]')")
    listed = {}
    for line in COMPLEXITY_LIST.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, value = line.split()
            listed[name] = int(value)
    found = _complexity_offenders()
    assert sorted(set(found) - set(listed)) == [], "new functions over the complexity limit"
    assert sorted(set(listed) - set(found)) == [], "listed but no longer over the limit: take them off"
    grown = {k: (listed[k], v) for k, v in found.items() if v > listed[k]}
    assert grown == {}, "listed functions grew more complex (listed, now)"
    assert len(listed) <= COMPLEXITY_MAX_ENTRIES


def test_pre_commit_runs_what_ci_lints():
    import yaml

    hooks = yaml.safe_load((ROOT / ".pre-commit-config.yaml").read_text())["repos"][0]["hooks"]
    ci = (ROOT / ".ci" / "run").read_text()
    lint = [ln.strip() for ln in ci.splitlines() if ln.strip().startswith(".venv/bin/ruff")]
    lint += [ln.split("#")[0].strip() for ln in ci.splitlines() if "boostnet.pipeline.graph --check" in ln]
    assert sorted(h["entry"] for h in hooks) == sorted(lint) and len(lint) == 3


# --- One idiom for the stage bodies ----------------------------------------------------------------
def _body_form(tree) -> tuple[int, list[int]]:
    """(how many ``stage = StageRun(...)`` assignments, lines of ``stage.out``/``stage.commit``
    calls that are not inside a ``with stage:`` block)."""
    inside, made = set(), 0
    for node in ast.walk(tree):
        if isinstance(node, ast.With) and any(
            isinstance(i.context_expr, ast.Name) and i.context_expr.id == "stage" for i in node.items
        ):
            inside.update(id(n) for n in ast.walk(node))
        if (
            isinstance(node, ast.Assign)
            and isinstance(node.value, ast.Call)
            and getattr(node.value.func, "id", "") == "StageRun"
            and [getattr(t, "id", "") for t in node.targets] == ["stage"]
        ):
            made += 1
    loose = [
        n.lineno
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and isinstance(n.func, ast.Attribute)
        and n.func.attr in ("out", "commit")
        and isinstance(n.func.value, ast.Name)
        and n.func.value.id == "stage"
        and id(n) not in inside
    ]
    return made, loose


def test_every_stage_body_uses_the_one_stagerun_form():
    from boostnet.pipeline.graph import STAGES

    bodies = {s.body.partition(":")[0] for s in STAGES.values()}
    mods = module_files(ROOT)
    with_stagerun = 0
    for mod in sorted(bodies):
        tree = ast.parse(mods[mod].read_text())
        made, loose = _body_form(tree)
        uses = "StageRun" in ast.unparse(tree)
        if not uses:
            continue  # report, plots: they write reports/, not a data stage folder
        with_stagerun += 1
        assert made >= 1 and loose == [], (
            f"{mod}: StageRun assignments {made}, writes outside `with stage:` {loose}"
        )
        assert "with StageRun(" not in mods[mod].read_text(), mod
    assert with_stagerun >= 8


def test_the_form_check_finds_a_write_outside_the_block():
    src = "def run(cfg):\n    stage = StageRun(cfg, 'x')\n    p = stage.out()\n    with stage:\n        stage.commit({})\n"
    assert _body_form(ast.parse(src)) == (1, [3])


def test_no_module_imports_another_modules_private_names():
    """What a module shares is public: no ``from x import _name`` and no ``x._name`` on another
    project module (bus once reached into scenario._read and simulation._schedule)."""
    mods = module_files(ROOT)
    bad = []
    for name, f in mods.items():
        tree = ast.parse(f.read_text())
        aliases = {}
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom) and (
                n.level or (n.module or "").startswith(("boostnet", "stages"))
            ):
                bad += [f"{name}: from {n.module} import {a.name}" for a in n.names if _private(a.name)]
                aliases.update({a.asname or a.name: a.name for a in n.names})
            elif isinstance(n, ast.Import):
                aliases.update({a.asname or a.name: a.name for a in n.names if a.name.startswith("boostnet")})
        for n in ast.walk(tree):
            if isinstance(n, ast.Attribute) and _private(n.attr) and isinstance(n.value, ast.Name):
                target = aliases.get(n.value.id)
                if target is not None and any(m == target or m.endswith("." + target) for m in mods):
                    bad.append(f"{name}: {n.value.id}.{n.attr}")
    assert bad == []


def _private(attr: str) -> bool:
    return attr.startswith("_") and not attr.startswith("__")


def test_every_key_the_stage_graph_names_is_a_settings_field():
    """Issue 33: a key sat in up to six places. The graph's keys (what lineage compares, make
    re-runs on and DVC tracks) must each be a settings section or field, so a misspelt or removed
    key cannot pass silently."""
    from boostnet.pipeline import settings
    from boostnet.pipeline.graph import STAGES

    paths = settings.field_paths()
    assert {"search", "search.hidden", "imitation.margins.sse_v", "evaluate.band"} <= paths
    named = {k for s in STAGES.values() for k in s.keys}
    assert sorted(named - paths) == [], "stage keys that are no settings field"
    # and every section is read by some stage (a section no stage depends on would change no artifact)
    sections = (
        {p for p in paths if "." not in p} - settings.OPTIONAL_SECTIONS - {"paths"}
    )  # folders, not results
    read = {k.split(".")[0] for k in named}
    assert sorted(sections - read) == [], "sections no stage's lineage compares"


def test_collect_refuses_a_fifo_in_its_out_folder_before_writing(tmp_path):
    from boostnet.report import collect

    out = tmp_path / "out"
    out.mkdir()
    p = make_fifo(out, "summary.md")
    with pytest.raises(ConfigError, match="out="):
        collect.run({"sweep_dir": str(tmp_path / "nosweep"), "out": str(out), "dpi": 50})
    assert is_fifo(p) and sorted(q.name for q in out.iterdir()) == ["summary.md"]


def test_a_swept_paths_group_gives_each_job_its_own_folders():
    from omegaconf import OmegaConf

    from boostnet.pipeline.callbacks import shared_folders

    cfg = {
        "paths": {"data_dir": "data", "reports_dir": "reports"},
        "hydra": {"overrides": {"task": ["paths=default,sweep"]}},
    }
    assert shared_folders(OmegaConf.create(cfg)) == []
