"""A fingerprint of the simulators: a sha256 prefix of every trace of 77 runs of
``boostnet.simulation.simulate`` and ``boostnet.dcbus.simulate_bus`` (issue 33's refactor check).

Every shipped scenario (cut to 0.12 s) on both plants with four controllers, batched, without
traces and one by one; a shadow controller; divergence raised and recorded; the long expert on
four scenarios; both bus files with five controller pairings, divergence raised and recorded.
Run it before and after a change to the simulators and compare the two outputs:

    python tools/sim_fingerprint.py > before.txt   # at the old commit
    python tools/sim_fingerprint.py > after.txt
    diff before.txt after.txt                       # no output: byte-identical simulations
"""

import hashlib
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from boostnet import bus, dcbus  # noqa: E402
from boostnet.controllers import make_expert  # noqa: E402
from boostnet.controllers.fixed import FixedDuty  # noqa: E402
from boostnet.controllers.pi import PICascade, PIPaper  # noqa: E402
from boostnet.errors import SimulationError  # noqa: E402
from boostnet.pipeline import settings  # noqa: E402
from boostnet.pipeline.paths import ROOT, SCENARIO_DIR  # noqa: E402
from boostnet.scenario import load_scenario  # noqa: E402
from boostnet.simulation import simulate  # noqa: E402
from boostnet.trial import compose  # noqa: E402

RUN = (
    "t_s vref_v vc_v il_a s decision load_ohm vin_v vc_meas_v il_meas_a n_steps diverged diverged_at_s "
    "agree shadow_decision load_cut_at_s load_cuts"
).split()
BUS = "t_s vbus_v vref_bus_v vc_v il_a io_a vref_v s n_steps diverged diverged_at_s load_cut_at_s load_cuts collapses"
DATA = tempfile.mkdtemp(prefix="sim_fingerprint_")  # nothing is written there: compose needs a folder


def digest(res, fields, extra: dict | None = None) -> str:
    m = hashlib.sha256()
    for k in fields:
        a = getattr(res, k)
        m.update(k.encode())
        m.update(b"none" if a is None else np.ascontiguousarray(a).tobytes())
    for k, a in sorted((extra or {}).items()):
        m.update(k.encode())
        m.update(np.ascontiguousarray(a).tobytes())
    return m.hexdigest()[:16]


def scenarios(plant: dict) -> tuple[list[str], list]:
    names = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
    names += sorted(f"select/{p.stem}" for p in (SCENARIO_DIR / "select").glob("*.yaml"))
    out = []
    for n in names:
        ref = str(SCENARIO_DIR / f"{n}.yaml") if n.startswith("select/") else n
        sc = load_scenario(
            ref, SCENARIO_DIR, ROOT, rng=np.random.default_rng(3), default_vin_v=plant["vin_v"]
        )
        out.append(sc.truncated(min(0.12, sc.duration_s)))
    return names, out


def single(out: list[str]) -> None:
    for plant_name in ("paper", "paper_100uF"):
        st = settings.load(compose([f"plant={plant_name}"], data_dir=DATA))
        plant = asdict(st.plant)
        names, scs = scenarios(plant)
        makers = {
            "mpc": lambda st=st: make_expert(asdict(st.expert)),
            "pi_tuned": lambda st=st: PICascade(**asdict(st.controllers.pi_tuned)),
            "pi_paper": lambda st=st: PIPaper(**asdict(st.controllers.pi_paper)),
            "fixed": lambda: FixedDuty(0.3),
        }
        for cn, mk in makers.items():
            for tag, record in (("batch", True), ("norecord", False)):
                res = simulate(scs, mk(), plant, seed=1, on_diverge="record", record=record)
                out.append(f"{plant_name} {tag} {cn} {digest(res, RUN, res.final)}")
        for name, sc in zip(names, scs):
            res = simulate([sc], makers["mpc"](), plant, seed=2, on_diverge="record")
            out.append(f"{plant_name} single {name} mpc {digest(res, RUN, res.final)}")
        res = simulate(scs, makers["pi_tuned"](), plant, shadow=makers["mpc"](), seed=4, on_diverge="record")
        out.append(f"{plant_name} shadow {digest(res, RUN, res.final)}")
        try:
            simulate(scs, FixedDuty(0.9), plant, seed=1, diverge_v=150.0)
            out.append("no raise")
        except SimulationError as e:
            out.append(f"raise {e}")
        res = simulate(scs, FixedDuty(0.9), plant, seed=1, diverge_v=150.0, on_diverge="record")
        out.append(f"{plant_name} diverge {digest(res, RUN, res.final)}")
    st = settings.load(compose(["variant=long"], data_dir=DATA))
    plant = asdict(st.plant)
    scs = [
        load_scenario(
            n, SCENARIO_DIR, ROOT, rng=np.random.default_rng(0), default_vin_v=plant["vin_v"]
        ).truncated(0.15)
        for n in ("paper_normal", "paper_load_double", "noise", "delay")
    ]
    res = simulate(scs, make_expert(asdict(st.expert)), plant, seed=0, on_diverge="record")
    out.append(f"long {digest(res, RUN, res.final)}")


def buses(out: list[str]) -> None:
    st = settings.load(compose([], data_dir=DATA))
    plant = asdict(st.plant)
    bs = [bus.load_bus(n, root=ROOT) for n in ("bus_share", "bus_cpl")]

    def mpc():
        return make_expert(asdict(st.expert))

    def show(tag, res):
        out.append(f"{tag} {digest(res, BUS.split())} {res.controllers} {res.pwm}")

    show("bus mpc", dcbus.simulate_bus(bs, mpc(), plant))
    show("bus mpc+pi", dcbus.simulate_bus(bs, [mpc(), PICascade(**asdict(st.controllers.pi_tuned))], plant))
    one = mpc()
    show("bus same twice", dcbus.simulate_bus(bs, [one, one], plant))
    show("bus fixed", dcbus.simulate_bus(bs, [FixedDuty(0.3), FixedDuty(0.35)], plant))
    show("bus diverge", dcbus.simulate_bus(bs, [FixedDuty(0.9), FixedDuty(0.9)], plant, diverge_v=150.0))
    try:
        dcbus.simulate_bus(bs, [FixedDuty(0.9), FixedDuty(0.9)], plant, diverge_v=150.0, on_diverge="raise")
        out.append("bus no raise")
    except SimulationError as ex:
        out.append(f"bus raise {ex}")


def main() -> int:
    out: list[str] = []
    single(out)
    buses(out)
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
