"""Two boost converters on one DC bus: the command line, and the shipped bus files (conf/bus/).

The physics, the file schema and the simulator are :mod:`boostnet.dcbus` (core); this module is
the user-facing command above the pipeline, and re-exports the physics' public names so that
``boostnet.bus.simulate_bus`` and the rest stay where the contract names them.

Command line::

    python -m boostnet.bus bus_share                         # mpc on both converters
    python -m boostnet.bus bus_cpl mpc ann_br --data-dir /tmp/base/data --out /tmp/bus.png
    python -m boostnet.bus my_bus.yaml mpc pi_tuned plant=paper expert.horizon=2

A bus name (conf/bus/) or a YAML path, then no or two controller names (the evaluate stage's
registry; one per converter), then Hydra overrides of the project's config. Prints the metrics
per segment; ``--out`` writes a PNG of the bus voltage and both output currents. Bad input: one
line, exit 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .dcbus import (  # noqa: F401 - the public names, re-exported
    BUS_KEYS,
    CABLE_OHM,
    CONVERTER_KEYS,
    DEFAULT_CONTROLLERS,
    MAX_COUPLING,
    MAX_DROOP_OHM,
    N_CONVERTERS,
    SHARED_KEYS,
    BusResult,
    BusScenario,
    Converter,
    bus_voltage,
    coupling_numbers,
    parse_bus,
    simulate_bus,
)
from .errors import ConfigError
from .scenario import MAX_FILE_BYTES


def bus_dir() -> Path:
    """The shipped bus scenarios: conf/bus/."""
    from .pipeline.paths import CONF_DIR

    return CONF_DIR / "bus"


def load_bus(ref: str, directory: Path | None = None, root: Path | None = None, default_vin_v: float = 70.0):
    """A bus scenario by shipped name (``conf/bus/<name>.yaml``) or path to a YAML file, read with
    the scenario files' strict YAML loader and size limit."""
    from .scenario import read_yaml, resolve_scenario_path

    path = resolve_scenario_path(str(ref), bus_dir() if directory is None else Path(directory), root)
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ConfigError("bus", f"{path} ({size} bytes)", f"a bus file of at most {MAX_FILE_BYTES} bytes")
    return parse_bus(read_yaml(path), default_vin_v=default_vin_v)


# ----------------------------------------------------------------------------------- command line
def _ignores_vref(ctrl) -> bool:
    """A network controller whose vref_v input has no weight (the paper's: Vref was constant in its
    training data and its input processing dropped it), so a drooped reference cannot move it."""
    arrays = getattr(ctrl, "arrays", None)
    features = getattr(ctrl, "features", None)
    if arrays is None or not features or "vref_v" not in features:
        return False
    return bool(np.all(np.asarray(arrays["W1"])[:, features.index("vref_v")] == 0))


def run(name: str, controllers=None, *overrides: str, data_dir="data"):
    """(BusResult, settings, notes): bus scenario ``name`` with controllers built from the project's
    config as :func:`boostnet.trial.run` builds them (``make_controller`` with the networks read
    through lineage from ``data_dir``)."""
    from dataclasses import asdict

    from .pipeline.lineage import Inputs
    from .pipeline.paths import ROOT, project_path
    from .pipeline.registry import CONTROLLERS, make_controller
    from .pipeline.runner import validate
    from .trial import compose

    names = list(DEFAULT_CONTROLLERS if controllers is None else controllers)
    if len(names) != N_CONVERTERS:
        raise ConfigError("controllers", names, f"{N_CONVERTERS} controller names (one per converter)")
    for c in names:
        if c not in CONTROLLERS:
            raise ConfigError("controller", c, f"one of {list(CONTROLLERS)}")
    st = validate(compose(list(overrides), data_dir))
    bus = load_bus(name, root=ROOT, default_vin_v=st.plant.vin_v)
    inputs = Inputs(project_path(st.paths.data_dir))
    built = {c: make_controller(c, st, inputs) for c in dict.fromkeys(names)}
    notes = [
        f"{c}: its network has no weight on vref_v (constant in its training data): droop cannot move its reference"
        for c, ctrl in built.items()
        if _ignores_vref(ctrl)
    ]
    ev = st.evaluate
    res = simulate_bus([bus], [built[c] for c in names], asdict(st.plant), diverge_v=float(ev.diverge_v))
    return res, st, notes


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m boostnet.bus",
        description="Two boost converters on one DC bus (cables, droop, shared ZIP load): metrics per segment.",
    )
    ap.add_argument("bus", help="a shipped bus scenario (conf/bus/<name>.yaml) or a path to a YAML file")
    ap.add_argument("rest", nargs="*", help="no or two controller names, then Hydra overrides key=value")
    ap.add_argument("--data-dir", default="data", help="where the trained networks are (default data)")
    ap.add_argument("--out", default=None, help="write a PNG of the bus voltage and output currents here")
    args = ap.parse_args(argv)
    from .trial import check_out, refusal_line, split_args

    names, overrides = split_args(args.rest)
    try:
        check_out(args.out)
        res, st, notes = run(args.bus, names or None, *overrides, data_dir=args.data_dir)
        ev = st.evaluate
        table = res.table(
            band=float(ev.band), steady_window_s=float(ev.steady_window_s), diverge_v=float(ev.diverge_v)
        )
        written = res.plot(args.out, dpi=int(st.report.dpi)) if args.out is not None else None
    except Exception as exc:  # noqa: BLE001 - a refusal is one line; anything else propagates
        line = refusal_line(exc, "a readable bus file and a writable path (--out)")
        if line is None:
            raise
        print(line, file=sys.stderr)
        return 2
    bus = res.buses[0]
    print(f"{bus.name}: {bus.description}" if bus.description else bus.name)
    print(table)
    for note in notes:
        print(f"note: {note}")
    if written is not None:
        print("figure: " + str(written).replace("\r", "\\r").replace("\n", "\\n"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
