"""``python -m boostnet.pipeline.tune``: tune the cascaded PI (boostnet.tuning) on the shipped
scenarios and print conf/controllers/default.yaml with the tuned gains."""

from __future__ import annotations

import argparse
import sys

import yaml

from boostnet import tuning
from boostnet.scenario import PAPER_SCENARIOS

from .paths import CONF_DIR, SCENARIO_DIR


def config_block(result: dict) -> str:
    """conf/controllers/default.yaml with the tuned gains (the file's whole content)."""
    g = ", ".join(f"{k}: {float(result[k])!r}" for k in tuning.GAINS)
    return (
        "pi_paper: {kp: 0.054, ki: 8.86, d_max: 0.95}\n"
        f"pi_tuned: {{{g}, i_max_a: {result['i_max_a']}, d_max: {result['d_max']}}}"
        f"   # produced by: python -m boostnet.pipeline.tune (seed {result['seed']})\n"
        "fixed_duty: {duty: 0.3}\n"
    )


def load_plant(name: str) -> dict:
    path = CONF_DIR / "plant" / f"{name}.yaml"
    if not path.is_file():
        raise SystemExit(
            f"error: --plant {name!r}: expected one of {sorted(q.stem for q in path.parent.glob('*.yaml'))}"
        )
    raw = yaml.safe_load(path.read_text())
    return {k: float(raw[k]) for k in ("l_h", "c_f", "rl_ohm", "fs_hz")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m boostnet.pipeline.tune", description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plant", default="paper", help="conf/plant/<name>.yaml (default: paper)")
    ap.add_argument("--scenarios", nargs="+", default=list(PAPER_SCENARIOS))
    args = ap.parse_args(argv)
    res = tuning.tune_cascade(
        load_plant(args.plant), args.scenarios, seed=args.seed, scenario_dir=SCENARIO_DIR
    )
    sys.stdout.write(config_block(res))
    sys.stdout.flush()
    err = sys.stderr
    print(
        f"# plant {args.plant}: tuned in {res['time_s']:.1f} s, {res['n_evaluated']} candidates; cost "
        f"{res['cost_start']:.4f} (analytic start) -> {res['cost']:.4f}; ITAE {res['itae']:.6g} V s^2; "
        f"outer phase margin {res['phase_margin_deg']:.1f} deg",
        file=err,
    )
    print("# analytic start: " + ", ".join(f"{k}={v:.4g}" for k, v in res["start"].items()), file=err)
    for name, m in res.get("verified", {}).items():
        print(
            f"# {name}: settling_s={[round(x, 5) for x in m['settling_time_s']]} overshoot_pct="
            f"{[round(x, 3) for x in m['overshoot_pct']]} sse_v="
            f"{[round(x, 4) for x in m['steady_state_error_v']]} peak_v={m['peak_v']:.3f}",
            file=err,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
