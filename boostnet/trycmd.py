"""python -m boostnet.try: controllers on one scenario, in seconds; a metrics table and a figure.

    python -m boostnet.try paper_load_double                      # mpc, ann_br, pi_tuned
    python -m boostnet.try my_scenario.yaml mpc pi_tuned plant=paper_100uF expert.horizon=2
    python -m boostnet.try vref_step mpc ann_br --out /tmp/step.png --data-dir data
    PYTHONPATH=examples python -m boostnet.try paper_normal mpc 'hysteresis:Hysteresis(band_a=0.5)'

Arguments: a scenario (a shipped name, conf/scenario/<name>.yaml, or a path to a YAML file), then
any controllers: names of the evaluate stage's (mpc, ann_br, ann_mlp, pi_paper, pi_tuned,
fixed_duty) or your own ``module:Class`` (a Controller subclass in a module in the current folder
or on PYTHONPATH, constructed with no arguments, or ``module:Class(key=value, ...)`` with literal
keyword arguments), then any Hydra overrides (key=value) of the project's config. The networks come from
<data-dir>/train/ (``make train``); left to the default controllers, a missing one is skipped with
a note. Prints the report's metrics table and writes the report's figure (default
<reports>/try/<scenario>.png). Bad input: one line, exit 2.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m boostnet.try",
        description="Run controllers on one scenario: metrics table and figure (the evaluate stage's closed loop).",
    )
    ap.add_argument(
        "scenario",
        nargs="?",
        help="a shipped scenario name (conf/scenario/; --list) or a path to a YAML file",
    )
    ap.add_argument(
        "rest",
        nargs="*",
        help="controllers (names or module:Class[(key=value, ...)]), then Hydra overrides key=value",
    )
    ap.add_argument(
        "--out", default=None, help="the figure's path (default <paths.reports_dir>/try/<scenario>.png)"
    )
    ap.add_argument("--data-dir", default="data", help="where the trained networks are (default data)")
    ap.add_argument("--dpi", type=int, default=None, help="figure resolution (default report.dpi)")
    ap.add_argument(
        "--list", action="store_true", help="list the scenarios, controllers and plants, then exit"
    )
    args = ap.parse_args(argv)
    if args.list:
        print(listing())
        return 0
    if args.scenario is None:
        print(
            "error: scenario=None is not allowed: expected a scenario name or YAML path (--list)",
            file=sys.stderr,
        )
        return 2
    from boostnet.errors import ConfigError
    from boostnet.pipeline.paths import project_path
    from boostnet.trial import check_out, controller_from_spec, refusal_line, run, split_args

    words, overrides = split_args(args.rest)
    try:
        from boostnet.pipeline.settings import MAX_DPI, MIN_DPI

        if args.dpi is not None and not MIN_DPI <= args.dpi <= MAX_DPI:
            raise ConfigError("--dpi", args.dpi, f"an integer in {MIN_DPI}..{MAX_DPI}")
        check_out(args.out)
        controllers = [controller_from_spec(w) for w in words]
        trial = run(controllers or None, args.scenario, *overrides, data_dir=args.data_dir)
        out = (
            args.out or project_path(trial.settings.paths.reports_dir) / "try" / f"{trial.scenario.name}.png"
        )
        written = trial.plot(out, args.dpi)
    except Exception as exc:  # noqa: BLE001 - a refusal is one line; anything else propagates
        line = refusal_line(exc, "a writable path (--out)")
        if line is None:
            raise
        print(line, file=sys.stderr)
        return 2
    sc = trial.scenario
    print(f"{sc.name}: {sc.description}" if sc.description else sc.name)
    print(trial.table())
    for note in trial.notes:  # the API's data_dir= is this command's --data-dir
        print(f"note: {note}".replace("or data_dir= ", "or --data-dir "))
    print("figure: " + str(written).replace("\r", "\\r").replace("\n", "\\n"))
    return 0


def listing() -> str:
    """What ``--list`` prints: the shipped scenarios (with their descriptions), the controllers
    (the default ones marked) and the plant and expert presets."""
    from boostnet.pipeline.paths import CONF_DIR, SCENARIO_DIR
    from boostnet.pipeline.registry import CONTROLLERS
    from boostnet.scenario import shipped_names, strict_yaml
    from boostnet.trial import DEFAULT_CONTROLLERS

    lines = ["scenarios (a name, or a path to a YAML file in the scenario schema):"]
    names = shipped_names(SCENARIO_DIR)
    width = max(map(len, names), default=0)
    for name in names:
        try:
            raw = strict_yaml((SCENARIO_DIR / f"{name}.yaml").read_text(encoding="utf-8"))
            desc = raw.get("description", "") if isinstance(raw, dict) else ""
        except Exception:  # noqa: BLE001 - a listing: a file the run would refuse is still listed
            desc = ""
        lines.append(f"  {name.ljust(width)}  {desc}".rstrip())
    lines.append(
        "controllers: " + ", ".join(f"{c} (default)" if c in DEFAULT_CONTROLLERS else c for c in CONTROLLERS)
    )
    for group in ("plant", "expert"):
        opts = sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))
        lines.append(f"{group}s ({group}=<name>): " + ", ".join(opts))
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
