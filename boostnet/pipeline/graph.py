"""The stage graph, declared once: each stage's entry, body, inputs, outputs and config keys.

Everything else is made from :data:`STAGES`: the Makefile's per-stage rules (``stages.mk``), the
DVC pipeline (``dvc.yaml``), the upstream folders a sweep job is seeded with
(:func:`upstream`) and the source files each stage depends on (:func:`sources`, the transitive
imports of its body). ``python -m boostnet.pipeline.graph`` rewrites the two generated files;
a test checks that the committed ones equal what this module generates.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

from .paths import ROOT


@dataclass(frozen=True)
class Stage:
    """One stage. ``reads``: upstream stages whose artifacts it needs; ``optional``: upstream
    stages it reads only where they exist (``dagger/`` under ``dataset=general``); ``target``:
    the file under the data (or reports) folder that make uses as the stage's output (a data
    stage's ``meta.json``: its commit writes it last, so a stage killed mid-commit is re-run); ``keys``:
    the config keys its outputs depend on: a top-level section, or ``section.key`` for only that
    leaf of it (lineage compares exactly these; make re-runs the stage when ARGS changes anything in
    a section it reads; DVC params);
    ``conf``: config files it reads (``group:<name>``, ``scenario:<key>`` (the file a key names,
    default ``default``), ``scenarios`` (all shipped ones), ``imitation`` (the validation scenarios,
    conf/scenario/select/)); ``outs``: what DVC caches."""

    name: str
    body: str
    help: str
    target: str
    reads: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    keys: tuple[str, ...] = ()
    conf: tuple[str, ...] = ()
    outs: tuple[str, ...] = ()
    in_make: bool = True
    keep_failed_target: bool = False  # export: a failed verification keeps its evidence file

    @property
    def entry(self) -> str:
        return f"stages.{self.name}"


BASE_CONF = ("file:conf/config.yaml", "group:scale", "group:dataset")
# What the closed-loop selection reads (search and train): the margins and validation scenarios, the
# plant and expert it runs, and the evaluate stage's metric options (boostnet.pipeline.evaluate.metric_options).
SELECTION_KEYS = (
    "imitation",
    "plant",
    "expert",
    "evaluate.band",
    "evaluate.steady_window_s",
    "evaluate.osc_window_s",
    "evaluate.diverge_v",
)
SELECTION_CONF = (*BASE_CONF, "group:plant", "group:expert", "imitation")

STAGES: dict[str, Stage] = {
    s.name: s
    for s in (
        Stage(
            "simulate",
            "boostnet.pipeline.simulate:run",
            "Simulate the expert MPC on the training scenario",
            target="data:simulate/meta.json",
            keys=("seed", "plant", "expert", "simulate", "dataset", "scale"),
            conf=(*BASE_CONF, "group:plant", "group:expert", "scenario:simulate.scenario=train"),
            outs=("data/simulate",),
        ),
        Stage(
            "split",
            "boostnet.pipeline.split:run",
            "Split the samples 60/20/20",
            target="data:split/meta.json",
            reads=("simulate",),
            keys=("seed", "split", "scale"),
            conf=BASE_CONF,
            outs=("data/split",),
        ),
        Stage(
            "search",
            "boostnet.pipeline.search:run",
            "Grid-search the hidden size (both models)",
            target="data:search/meta.json",
            reads=("split",),
            keys=(
                "seed",
                "features",
                "models",
                "search",
                "train.restarts",
                *SELECTION_KEYS,
                "scale",
            ),
            conf=SELECTION_CONF,
            outs=("data/search",),
        ),
        Stage(
            "train",
            "boostnet.pipeline.train:run",
            "Train the BR network and the MLP baseline",
            target="data:train/meta.json",
            reads=("search", "split"),
            keys=(
                "seed",
                "features",
                "models",
                "train",
                "search",
                *SELECTION_KEYS,
                "scale",
            ),
            conf=SELECTION_CONF,
            outs=("data/train",),
        ),
        Stage(
            "dagger",
            "boostnet.pipeline.dagger:run",
            "DAgger vs behaviour cloning (dataset=general)",
            target="data:dagger/meta.json",
            reads=("simulate", "split", "search"),
            optional=("train",),
            # of the evaluate section only what its networks depend on (a later evaluate's scenarios
            # and controllers do not): key by key, so evaluating them on other scenarios needs no re-run
            keys=(
                "seed",
                "features",
                "models",
                "dagger",
                "dataset",
                "evaluate.band",
                "evaluate.steady_window_s",
                "plant",
                "expert",
                "scale",
            ),
            conf=(*BASE_CONF, "group:plant", "group:expert", "group:dagger", "scenarios"),
            outs=("data/dagger",),
            in_make=False,
        ),
        Stage(
            "evaluate",
            "boostnet.pipeline.evaluate:run",
            "Run every controller on every scenario",
            target="data:evaluate/meta.json",
            reads=("train",),
            optional=("dagger",),
            keys=("seed", "plant", "expert", "controllers", "evaluate", "scale"),
            conf=(*BASE_CONF, "group:plant", "group:expert", "group:controllers", "scenarios"),
            outs=("data/evaluate",),
        ),
        Stage(
            "export",
            "boostnet.export.stage:run",
            "Export the networks to ONNX and C99, verified (data/export/<model>/)",
            target="data:export/meta.json",
            reads=("train", "split"),
            keys=("seed", "plant", "train", "export", "evaluate", "scale"),
            conf=(*BASE_CONF, "group:plant", "scenarios"),
            outs=("data/export",),
            keep_failed_target=True,
        ),
        Stage(
            "cost",
            "boostnet.pipeline.cost:run",
            "Decision cost: operations and C time per decision, expert MPC vs the networks",
            target="data:cost/meta.json",
            reads=("train", "split"),
            keys=("plant", "expert", "train"),
            conf=(*BASE_CONF, "group:plant", "group:expert"),
            outs=("data/cost",),
        ),
        Stage(
            "report",
            "boostnet.report.stage:run",
            "Write reports/report.{md,html}, figures, metrics.json",
            target="reports:report.html",
            reads=("evaluate", "train", "search", "split", "simulate", "cost"),
            optional=("dagger",),
            keys=("seed", "report", "train", "plant", "expert", "scale"),
            conf=(*BASE_CONF, "group:plant", "group:expert"),
            outs=("reports/report.md", "reports/report.html", "reports/claims.json", "reports/figures"),
        ),
        Stage(
            "plots",
            "boostnet.report.plots:run",
            "CSV plot data for `dvc plots` (reports/plots/*.csv)",
            target="reports:plots/evaluate.csv",
            reads=("evaluate", "train", "search"),
            outs=("reports/plots",),
        ),
    )
}


def upstream(stage: str, optional: bool = True) -> tuple[str, ...]:
    """Every stage ``stage`` reads, transitively, in pipeline order (``optional`` ones included)."""
    seen: set[str] = set()
    todo = [stage]
    while todo:
        s = STAGES[todo.pop()]
        for up in (*s.reads, *(s.optional if optional else ())):
            if up not in seen:
                seen.add(up)
                todo.append(up)
    return tuple(s for s in STAGES if s in seen)


# --- Sources: a stage depends on every project file its body imports, transitively ------------
PACKAGES = ("boostnet", "stages")


def _module_file(name: str) -> Path | None:
    """The project file of module ``name`` (found on disk: nothing is imported), else None."""
    parts = name.split(".")
    if parts[0] not in PACKAGES:
        return None
    base = ROOT.joinpath(*parts)
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def import_closure(*modules: str) -> set[str]:
    """Project files (root-relative) the modules import, transitively, function-level imports too."""
    seen: dict[str, Path] = {}
    todo = list(modules)
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for i in range(1, len(parts) + 1):
            mod = ".".join(parts[:i])
            f = _module_file(mod)
            if f is None or mod in seen:
                continue
            seen[mod] = f
            pkg = mod if f.name == "__init__.py" else mod.rpartition(".")[0]
            for node in ast.walk(ast.parse(f.read_text())):
                if isinstance(node, ast.Import):
                    todo += [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1] if node.level else []
                    m = ".".join([*base, *([node.module] if node.module else [])])
                    todo += [m, *(f"{m}.{a.name}" for a in node.names)]
    # A module's C source beside it (compiled at run time, e.g. controllers/mpc_long.c) counts too.
    files = set(seen.values()) | {f.with_suffix(".c") for f in seen.values() if f.with_suffix(".c").is_file()}
    return {f.relative_to(ROOT).as_posix() for f in files}


def sources(stage: str) -> list[str]:
    """The files a stage's artifacts depend on: its entry and its body's import closure.

    The runner (whole-config validation, one-line errors) is left out: it can refuse a config,
    never change an artifact.
    """
    s = STAGES[stage]
    return sorted(import_closure(s.body.partition(":")[0]) | {f"stages/{stage}.py", "stages/__init__.py"})


# --- Generated files -----------------------------------------------------------------------------
HEADER = "Generated by `python -m boostnet.pipeline.graph` from boostnet/pipeline/graph.py: do not edit."


def _make_target(s: Stage) -> str:
    where, _, path = s.target.partition(":")
    return f"$({'DATA' if where == 'data' else 'REPORTS'})/{path}"


def _make_conf(token: str) -> str:
    kind, _, arg = token.partition(":")
    if kind == "file":
        return arg
    if kind == "group":
        return f"$(call _group,{arg})"
    if kind == "scenarios":
        return "$(wildcard conf/scenario/*.yaml)"
    if kind == "imitation":  # the closed-loop selection's validation scenarios
        return "$(wildcard conf/scenario/select/*.yaml)"
    key, _, default = arg.partition("=")
    return f"$(call _scenario,$(or $(call _arg,{key}),{default}))"


def make_include() -> str:
    """``stages.mk``: each stage's make variables, one line each; the Makefile's ``stage_rule``
    template turns them into its rule (``TARGET_<s>: READS_<s>'s targets, SRC_<s>, CONF_<s>``)."""
    made = [s for s in STAGES.values() if s.in_make]
    out = [f"# {HEADER}", f"STAGES := {' '.join(s.name for s in made)}"]
    for s in made:
        n = s.name
        out += [
            f"TARGET_{n} := {_make_target(s)}",
            f"READS_{n} := {' '.join(u for u in s.reads if STAGES[u].in_make)}",
            f"KEYS_{n} := {' '.join(dict.fromkeys(k.split('.')[0] for k in s.keys))}",  # make: whole sections
            f"CONF_{n} := {' '.join(_make_conf(c) for c in s.conf)}",
            f"SRC_{n} := {' '.join(sources(n))}",
        ]
        if (
            s.keep_failed_target
        ):  # a failed check keeps its file (the evidence), dated 1970: the next make re-runs
            out.append(f"KEEP_FAILED_{n} := 1")
    out += [f"{s.name}: $(TARGET_{s.name}) ## {s.help}" for s in made]
    return "\n".join(out) + "\n"


def dvc_yaml() -> str:
    """``dvc.yaml``: the same stages for DVC, reading the composed config ``params.yaml``."""
    import yaml

    stages = {}
    for s in STAGES.values():
        if not s.in_make:
            continue
        deps = [f"data/{u}" for u in s.reads if STAGES[u].in_make]
        for c in s.conf:
            kind, _, arg = c.partition(":")
            if kind == "scenarios":
                deps.append("conf/scenario")
            elif kind == "imitation":
                deps.append("conf/scenario/select")
            elif kind == "scenario":
                deps.append(f"conf/scenario/${{{arg.partition('=')[0]}}}.yaml")
        deps += sources(s.name)
        st = {"cmd": f"python -m {s.entry} --config-dir . --config-name params"}
        if s.keys:
            st["params"] = list(s.keys)
        st["deps"] = deps
        outs = []
        for o in s.outs:
            if o == "reports/figures":  # `make bench` adds decision_cost.png here; the report includes it
                outs.append({o: {"persist": True}})
            elif o == "reports/plots":
                outs.append({o: {"cache": False}})
            else:
                outs.append(o)
        st["outs"] = outs
        if s.name == "report":
            st["metrics"] = [{"reports/metrics.json": {"cache": False}}]
        stages[s.name] = st
    body = yaml.safe_dump({"stages": stages, "plots": DVC_PLOTS}, sort_keys=False, width=110)
    return (
        f"# {HEADER}\n# DVC pipeline (docs/scaling-out.md): `make dvc-repro [ARGS=...]` writes params.yaml "
        "(the composed\n# config) and runs `dvc repro`; artifacts stay in data/ and reports/.\n" + body
    )


# `dvc plots show` / `dvc plots diff`: the CSV files of the plots stage, and the report's figures.
_TRACES = ["mpc", "ann_br", "ann_mlp", "pi_tuned"]
DVC_PLOTS = [
    {
        "reports/plots/search.csv": {
            "title": "Grid search - validation accuracy (mean over seeds) vs hidden size",
            "x": "hidden",
            "y": ["br_val_accuracy", "mlp_val_accuracy"],
        }
    },
    {"reports/plots/br_history.csv": {"title": "trainbr - data MSE per epoch", "x": "epoch", "y": "mse"}},
    {
        "reports/plots/traces_paper_normal.csv": {
            "title": "paper_normal (Fig. 7) - output voltage (V)",
            "x": "t_s",
            "y": _TRACES,
        }
    },
    {
        "reports/plots/traces_paper_load_double.csv": {
            "title": "paper_load_double (Fig. 9) - output voltage (V)",
            "x": "t_s",
            "y": _TRACES,
        }
    },
    {
        "iae": {
            "title": "IAE per controller and scenario (V s, summed over the segments)",
            "template": "bar_horizontal",
            "x": "iae_vs",
            "y": {"reports/plots/evaluate.csv": "label"},
        }
    },
    "reports/figures",
]

GENERATED = {"stages.mk": make_include, "dvc.yaml": dvc_yaml}


def main(argv: list[str] | None = None) -> int:
    """Rewrite the generated files (``--check``: exit 1 and name the stale ones instead)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m boostnet.pipeline.graph", description=main.__doc__)
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a generated file is stale")
    check = ap.parse_args(argv).check
    stale = []
    for name, fn in GENERATED.items():
        text, path = fn(), ROOT / name
        if path.is_file() and path.read_text() == text:
            continue
        stale.append(name)
        if not check:
            path.write_text(text)
    if stale:
        print(
            ("stale (run python -m boostnet.pipeline.graph): " if check else "rewrote: ") + ", ".join(stale)
        )
    return 1 if stale and check else 0


if __name__ == "__main__":
    sys.exit(main())
