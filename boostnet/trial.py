"""Try controllers on one scenario in a few lines: the evaluate stage's closed loop, no files needed.

    from boostnet.trial import run
    trial = run(["mpc", "ann_br", "pi_tuned"], "paper_load_double", "plant=paper_100uF")
    print(trial.table())          # the report's metrics per controller and segment, as text
    trial.plot("fig.png")         # the report's figure: voltage, current, zooms around each event

``run`` composes the project's config (``conf/``) with the given Hydra overrides, checks it as
every stage does, builds the controllers from it (the networks from ``<data_dir>/train/``, read
through lineage) and runs each with :func:`boostnet.pipeline.evaluate.closed_loop`, which the
evaluate stage runs too: the same config gives the same metrics as ``evaluate/metrics.parquet``.
``python -m boostnet.try`` is the command line around it.

This module sits at the top, beside ``stages/``: it reads the config and the data folder
(pipeline) and draws the report's figure (report).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from boostnet.errors import ConfigError, OverrideError

#: Controllers tried when none are named: the MPC, the paper's BR network and the tuned PI.
DEFAULT_CONTROLLERS = ("mpc", "ann_br", "pi_tuned")


def _allowed() -> str:
    from boostnet.pipeline.registry import CONTROLLERS

    return (
        f"one of {list(CONTROLLERS)}, the name of a controllers.<name> entry with _target_, or a "
        "boostnet.controllers.base.Controller object (on the command line: module:Class)"
    )


def compose(overrides=(), data_dir: str | Path = "data"):
    """The project's config with ``overrides`` (Hydra syntax), checked; ConfigError otherwise."""
    from boostnet.pipeline.entry import compose_config

    overrides = [f"paths.data_dir={data_dir}", *overrides]
    cfg, line = compose_config("config", overrides)
    if line is not None:  # the line names the override at fault, not every one composed
        raise OverrideError(line)
    return cfg


def is_override(word: str) -> bool:
    """A Hydra override (key=value), not a controller: an "=" with no ":" before it
    (``mymod:Hysteresis(band_a=0.5)`` is a controller, ``hydra.run.dir=/a:b`` an override)."""
    return "=" in word and ":" not in word.partition("=")[0]


def split_args(rest) -> tuple[list[str], list[str]]:
    """A command line's positional words: (controllers, Hydra overrides key=value), in their order."""
    return [a for a in rest if not is_override(a)], [a for a in rest if is_override(a)]


SPEC_ALLOWED = (
    "module:Class or module:Class(key=value, ...) with literal values (numbers, strings, True, False, None, "
    "lists), the module a .py file in the current folder or on PYTHONPATH"
)


def controller_from_spec(word: str):
    """A command line's controller: a name as it is (the registry's or a ``controllers.<name>``
    entry's), ``module:Class`` constructed with no arguments, ``module:Class(band_a=0.5, ...)`` with
    those keyword arguments (literals only)."""
    import ast

    from boostnet.pipeline.registry import CONTROLLERS, build_controller

    word = word.strip()
    if ":" not in word:  # a name: the registry's, or a controllers.<name> entry's (run checks which)
        if "." in word and word not in CONTROLLERS:
            raise ConfigError("controller", word, f"{SPEC_ALLOWED} (a colon between module and class)")
        return word
    ref, paren, args = word.partition("(")
    params = {}
    if paren:
        try:
            call = ast.parse("f(" + args, mode="eval").body  # the text after the class name
            if not isinstance(call, ast.Call) or call.args or any(k.arg is None for k in call.keywords):
                raise ValueError("keyword arguments only")
            params = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
        except (SyntaxError, ValueError, TypeError):
            raise ConfigError("controller", word, SPEC_ALLOWED) from None
    return build_controller(ref, ref, params, target_key="controller")


def check_out(out) -> None:
    """A figure path given on the command line must be a regular file or a new path: never a
    folder, a device node or a FIFO, which the atomic write would replace (one line otherwise)."""
    if out is None:
        return
    if Path(out).is_dir():
        raise ConfigError("--out", out, "a file path for the PNG (this is a folder)")
    from boostnet.artifact_io import check_target

    check_target(out, "--out")


def refusal_line(exc: BaseException, expected: str) -> str | None:
    """The one ``error:`` line a command prints for a refused input (exit 2), None for anything else.

    ``expected``: what an OSError means the user should give (e.g. "a writable path (--out)")."""
    from boostnet.errors import MissingArtifactError, SimulationError

    if isinstance(exc, MissingArtifactError):
        return f"error: {exc} (make {exc.stage}, or --data-dir a data folder that has it)"
    if isinstance(exc, (ConfigError, SimulationError)):
        return f"error: {exc}"
    if isinstance(exc, OSError):
        line = f"error: {exc.filename or ''}: {exc.strerror or exc}: expected {expected}"
        return line.replace("\r", "\\r").replace("\n", "\\n")  # one line, whatever a path holds
    return None


@dataclass
class Trial:
    """Controllers run on one scenario: traces (long form, full resolution), metrics (long form:
    controller, scenario, segment, metric, value) and what they were run with."""

    scenario: object  # boostnet.scenario.Scenario
    controllers: list[str]
    traces: pd.DataFrame
    metrics: pd.DataFrame
    settings: object  # boostnet.pipeline.settings.Settings
    notes: list[str] = field(default_factory=list)
    _view: object = field(default=None, init=False, repr=False, compare=False)

    def view(self):
        """The report's view of these metrics (boostnet.report.view.EvalView), built once."""
        if self._view is None:
            from boostnet.report.view import EvalView

            meta = {"scenarios": {self.scenario.name: self.scenario.to_dict()}}
            self._view = EvalView(self.metrics, meta)
        return self._view

    def to_pandas(self) -> pd.DataFrame:
        """The traces: controller, scenario, t_s, vref_v, vc_v, il_a, s, load_ohm."""
        return self.traces

    def metric(self, controller: str, name: str, segment: int = 0) -> float:
        m = self.metrics
        sel = m[(m["controller"] == controller) & (m["segment"] == segment) & (m["metric"] == name)]
        if sel.empty:
            raise KeyError(f"no metric {name!r} for {controller!r} in segment {segment}")
        return float(sel["value"].iloc[0])

    def regulates(self, controller: str) -> bool:
        """The whole scenario: every segment regulates (its own verdict, ``regulates`` per segment)."""
        return self.view().regulates(controller, self.scenario.name, float(self.settings.evaluate.band))[0]

    def table(self) -> str:
        """The report's per-segment metrics table of this scenario, as aligned plain text: each
        segment's own "regulates" verdict in the last column, the whole scenario's below the table."""
        from boostnet.report.tables import scenario_metrics_table

        band = float(self.settings.evaluate.band)
        t = scenario_metrics_table(self.view(), self.scenario.name, band=band)
        cols = list(t.columns)
        rows = [[r[0].replace("\\_", "_"), *r[1:]] for r in t.rows]
        width = [max(len(str(x)) for x in col) for col in zip(cols, *rows)]
        fmt = lambda row: "  ".join(  # noqa: E731
            str(x).ljust(w) if j < 2 or j == len(row) - 1 else str(x).rjust(w)
            for j, (x, w) in enumerate(zip(row, width))
        ).rstrip()
        lines = [fmt(cols), "  ".join("-" * w for w in width), *(fmt(r) for r in rows)]
        whole = ", ".join(f"{c} {'yes' if self.regulates(c) else 'no'}" for c in self.controllers)
        lines.append(
            f"regulates (per segment): the whole last {1e3 * float(self.settings.evaluate.osc_window_s):g} ms "
            f"(at most half the segment) within ±{100 * band:g} % of Vref, no limit cycle, no divergence"
        )
        lines.append(f"regulates (whole scenario, every segment): {whole}")
        return "\n".join(lines)

    def figure(self, dpi: int | None = None) -> tuple[bytes, str]:
        """(PNG bytes, caption note) of the report's trace figure for this scenario."""
        from dataclasses import asdict

        from boostnet.report.figures import trace_figure

        opts = dict(
            asdict(self.settings.report), steady_window_s=float(self.settings.evaluate.steady_window_s)
        )
        if dpi is not None:
            opts["dpi"] = int(dpi)
        return trace_figure(self.traces, self.view(), self.scenario.name, opts)

    def plot(self, path: str | Path, dpi: int | None = None) -> Path:
        """Write :meth:`figure` to ``path`` (PNG; folders created; replaced whole)."""
        from boostnet import artifact_io

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        artifact_io.write_bytes(self.figure(dpi)[0], path)
        return path


def run(  # noqa: C901 (tools/complexity.txt)
    controllers=None, scenario: str = "paper_normal", *overrides: str, data_dir: str | Path = "data"
) -> Trial:
    """Run ``controllers`` on ``scenario`` (a shipped name or a YAML path) under the config with
    ``overrides``.

    ``controllers``: one or a list of registry names (the evaluate stage's, default
    :data:`DEFAULT_CONTROLLERS`), names of ``controllers.<name>`` entries with ``_target_`` in the
    config (or in ``overrides``), and your own :class:`~boostnet.controllers.base.Controller`
    objects, each named by its ``name`` attribute or else its class name (names must be
    distinct). An ANN controller needs its network in ``data_dir`` (``make train``): a named one
    that is missing raises MissingArtifactError; left to the default, it is skipped with a note.
    Bad input raises ConfigError (one line); a controller of yours whose ``decide`` returns
    something other than one switch state (or duty) per scenario raises SimulationError."""
    from boostnet.controllers.base import Controller, named
    from boostnet.errors import MissingArtifactError
    from boostnet.pipeline.evaluate import closed_loop, load_scenarios
    from boostnet.pipeline.lineage import Inputs
    from boostnet.pipeline.paths import project_path
    from boostnet.pipeline.registry import (
        ANN_CONTROLLERS,
        CONTROLLERS,
        check_name,
        make_controller,
        network_folder,
    )
    from boostnet.pipeline.runner import fits, validate

    named_ = controllers is not None
    if isinstance(controllers, (str, Controller)):
        controllers = [controllers]
    if named_ and not isinstance(controllers, (list, tuple)):
        raise ConfigError("controllers", controllers, f"{_allowed()}, or a list of them")
    items = list(controllers) if named_ else list(DEFAULT_CONTROLLERS)
    names = []
    for k, c in enumerate(items):
        if isinstance(c, Controller):
            items[k] = c = named(c)
            check_name(f"{type(c.inner).__name__}.name", c.name)
        elif isinstance(c, type) and issubclass(c, Controller):
            raise ConfigError(
                "controller", c.__name__, f"{_allowed()} (an instance: {c.__name__}(...), not the class)"
            )
        elif not isinstance(c, str):
            raise ConfigError("controller", type(c).__name__, _allowed())
        names.append(c if isinstance(c, str) else c.name)
    if not names or len(set(names)) != len(names):
        raise ConfigError(
            "controllers", names, "distinct names (registry names, or your controllers' name attributes)"
        )
    if not isinstance(scenario, (str, Path)) or not str(scenario).strip():
        raise ConfigError(
            "scenario", scenario, "a shipped scenario name (conf/scenario/) or a path to a YAML file"
        )
    from boostnet.pipeline.paths import ROOT, SCENARIO_DIR
    from boostnet.scenario import resolve_scenario_path

    resolve_scenario_path(str(scenario), SCENARIO_DIR, ROOT)  # named 'scenario' (did you mean ...?)
    by_name = [c for c in items if isinstance(c, str)]
    # evaluate.controllers lists the names (registry, or controllers.<name> entries of the config);
    # your objects are not in the config: with only those the MPC stands in for the config's own
    # checks, and the size is checked below for all of them.
    listed = "[" + ",".join(by_name or ["mpc"]) + "]"
    cfg = compose(
        [
            *overrides,
            f"evaluate.controllers={listed}",
            f"evaluate.scenarios=[{_quoted(str(scenario))}]",
        ],
        data_dir,
    )
    entries = cfg.get("controllers") or {}
    for n in by_name:
        if n not in CONTROLLERS and not (isinstance(entries.get(n), Mapping) and "_target_" in entries[n]):
            raise ConfigError("controller", n, _allowed())
    st = validate(cfg)  # every check a stage makes (schema, scenario files, gains, sizes)
    (sc,) = load_scenarios(st, [str(scenario)])
    fits("controllers x scenario x plant.fs_hz", len(names) * sc.periods(st.plant.fs_hz))
    inputs = Inputs(project_path(st.paths.data_dir))
    built, notes = [], []
    for n, c in zip(names, items):
        if not isinstance(c, str):
            built.append(c)
            continue
        try:
            built.append(make_controller(n, st, inputs))
        except MissingArtifactError as exc:
            if named_ or n not in ANN_CONTROLLERS:
                raise
            folder, stage = network_folder(n, st)
            notes.append(
                f"{n} skipped: no network in {exc.path} (make {stage}, or data_dir= a data folder with {folder}/)"
            )
    if not built:
        raise ConfigError("controllers", names, "at least one controller that can run")
    traces, metrics = [], []
    for ctrl in built:
        res, met = closed_loop(ctrl, [sc], st)
        traces.append(res.traces())
        metrics.append(met)
    return Trial(
        scenario=sc,
        controllers=[c.name for c in built],
        traces=pd.concat(traces, ignore_index=True),
        metrics=pd.concat(metrics, ignore_index=True)[
            ["controller", "scenario", "segment", "metric", "value"]
        ],
        settings=st,
        notes=notes,
    )


def _quoted(ref: str) -> str:
    """A scenario path as one element of a Hydra list (quoted when it holds grammar characters)."""
    if any(ch in ref for ch in " ,[]{}()='\"\\:$"):
        return "'" + ref.replace("\\", "\\\\").replace("'", "\\'") + "'"
    return ref
