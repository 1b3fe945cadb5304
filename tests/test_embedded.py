"""The emulated Cortex-M4 (boostnet.export.embedded, bench.bench_embedded): the counter counts, and
the controllers decide on the target as on the host.

Skipped without the toolchain (gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm), unless
BOOSTNET_REQUIRE_ARM=1 (CI), where a missing toolchain fails.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys

import numpy as np
import pytest

from boostnet.export import c_export, embedded, synthetic
from boostnet.network import decide, forward

from .stagehelp import ROOT

FEATURES = ["vref_v", "vc_v", "il_a"]


@pytest.fixture(scope="module")
def tc():
    t = embedded.find_toolchain()
    if t is None:
        msg = embedded.missing_line()
        if os.environ.get("BOOSTNET_REQUIRE_ARM") == "1":
            pytest.fail(msg + " and BOOSTNET_REQUIRE_ARM=1")
        pytest.skip(msg)
    return t


LOOP_GLUE = r"""
int bn_decide(int k)
{
    int n = LOOP_N * (k + 1);
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    return n;
}
void bn_aux(int k, double out[2]) { out[0] = (double)k; out[1] = 0.5; }
"""


def _states(k: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "vref_v": np.full(k, 95.0),
        "vc_v": rng.uniform(88.0, 100.0, k),
        "il_a": rng.uniform(0.0, 40.0, k),
    }


def test_count_stream_splits_at_the_mark():
    """The counter on a hand-written log: lines before, between and after the marker's address."""
    line = "Trace 0: 0x7f00 [00800408/{:08x}/00000110/ff000201] f\n"
    log = "".join(line.format(pc) for pc in [0x10, 0x12, 0x60, 0x20, 0x22, 0x24, 0x60, 0x30])
    assert embedded.count_stream(io.BytesIO(log.encode()), 0x60, chunk=7) == [2, 4, 2]


def test_counter_counts_a_loop_of_known_length(tc, tmp_path):
    """Exec-log counter: a 2-instruction loop of 100 (k + 1) passes gives 200 (k + 1) instructions,
    within the fixed cost of one instruction (the loop count's set-up); same run, same counts."""
    glue = LOOP_GLUE.replace("LOOP_N", "100")
    null = embedded.null_overhead(4, tmp_path / "null", tc)
    runs = [
        embedded.run_program(embedded.Program("loop", 4, glue), tmp_path / f"loop{i}", tc) for i in range(2)
    ]
    counts = embedded.instructions(runs[0], null)
    assert np.all(counts - 200 * np.arange(1, 5) == counts[0] - 200)
    assert 0 <= counts[0] - 200 <= 2
    assert runs[0].segments == runs[1].segments  # deterministic
    assert runs[0].decisions.tolist() == [0, 0, 0, 0] and runs[0].aux[:, 0].tolist() == [0, 1, 2, 3]


def test_systick_counter_counts_a_loop(tc, tmp_path):
    """-icount shift=0 and SysTick: 200 000 (k + 1) instructions, within one tick (40)."""
    glue = LOOP_GLUE.replace("LOOP_N", "100000")
    null = embedded.null_overhead(3, tmp_path / "null", tc, "systick")
    r = embedded.run_program(embedded.Program("loop", 3, glue), tmp_path / "loop", tc, "systick")
    counts = embedded.instructions(r, null)
    assert np.all(np.abs(counts - 200_000 * np.arange(1, 4)) <= embedded.TICK_INSTRUCTIONS)


def test_network_on_target_equals_host(tc, tmp_path):
    """The exported C in float64 decides on the target as numpy does, its score within an ulp or
    two (newlib's tanh against numpy's); float32: the flips, if any, are at small margins."""
    a = synthetic.law_network(15)
    st = _states(40)
    X = np.column_stack([st[f] for f in FEATURES])
    null = embedded.null_overhead(40, tmp_path / "null", tc)
    r64 = embedded.run_program(embedded.network_program(a, FEATURES, st), tmp_path / "f64", tc)
    assert np.array_equal(r64.decisions, decide(a, X))
    assert np.max(np.abs(r64.aux[:, 0] - forward(a, X))) < 1e-12
    r32 = embedded.run_program(embedded.network_program(a, FEATURES, st, float32=True), tmp_path / "f32", tc)
    margin = np.abs(forward(a, X) - float(a["threshold"]))
    flipped = r32.decisions != decide(a, X)
    assert np.all(margin[flipped] < 1e-4)
    assert np.max(np.abs(r32.aux[:, 0] - forward(a, X))) < 1e-4
    c64, c32 = embedded.instructions(r64, null), embedded.instructions(r32, null)
    assert np.median(c32) < np.median(c64)  # float32 in hardware, float64 in soft float
    assert r64.size["controller_objects"]["text"] > 0


def test_rational_activation(tc, tmp_path):
    """The export's cheaper activation: fewer instructions, the same decisions away from the threshold."""
    a = synthetic.law_network(15)
    st = _states(30, seed=1)
    X = np.column_stack([st[f] for f in FEATURES])
    null = embedded.null_overhead(30, tmp_path / "null", tc)
    base = embedded.run_program(embedded.network_program(a, FEATURES, st, float32=True), tmp_path / "t", tc)
    rat = embedded.run_program(
        embedded.network_program(a, FEATURES, st, float32=True, activation="rational"), tmp_path / "r", tc
    )
    assert np.median(embedded.instructions(rat, null)) < np.median(embedded.instructions(base, null))
    margin = np.abs(forward(a, X) - float(a["threshold"]))
    assert np.all(margin[rat.decisions != decide(a, X)] < 1e-3)


def test_rational_option_of_the_export():
    a = synthetic.law_network(4)
    src, _ = c_export.generate(a, FEATURES)
    rat, _ = c_export.generate(a, FEATURES, activation="rational")
    assert "bn_act" not in src and "BN_TANH(z + B1[i])" in src
    assert "bn_act(z + B1[i])" in rat and "Activation: rational" in rat
    with pytest.raises(ValueError, match="activation"):
        c_export.generate(a, FEATURES, activation="relu")


def test_experts_on_target_equal_host(tc, tmp_path):
    """The N = 1 expert (bench_decision's C) and the long expert's branch and bound (mpc_long.c):
    the target's decisions are the host's; for the long expert the cost bit for bit and the nodes."""
    from bench import bench_embedded as be
    from boostnet.controllers import MPC, make_expert, mpc_long_c

    s = be.replay(30)
    ctx = be.context(s)
    null = embedded.null_overhead(s["vc_v"].size, tmp_path / "null", tc)
    r = embedded.run_program(be.n1_program(s, ctx), tmp_path / "n1", tc)
    e = s["expert"]
    ref = MPC(horizon=1, k_a_per_v=e["k_a_per_v"], i_bias_a=e["i_bias_a"], i_max_a=e["i_max_a"]).decide(
        s["vc_v"], s["il_a"], s["vref_v"], ctx
    )
    assert np.array_equal(r.decisions, ref)
    assert np.all(embedded.instructions(r, null) > 100)

    sl = be.replay(3, expert="mpc_long")
    cl = be.context(sl)
    ctrl = make_expert(sl["expert"])
    idx, cost, nodes = mpc_long_c.solve_c(ctrl, sl["vc_v"], sl["il_a"], sl["vref_v"], cl)
    prog = embedded.long_expert_program(
        ctrl, sl["vc_v"], sl["il_a"], sl["vref_v"], sl["g_s"], sl["vin_v"], sl["model"], sl["t_s"]
    )
    rl = embedded.run_program(prog, tmp_path / "long", tc, "systick")
    assert np.array_equal(rl.decisions, idx % 2)
    assert np.array_equal(rl.aux[:, 0], cost, equal_nan=True)
    assert np.array_equal(rl.aux[:, 1], nodes.astype(np.float64))


def test_long_expert_float32_variant(tc, tmp_path):
    """mpc_long.c as its float32 variant: the target's decisions are the same build's on this host
    (the emulator is faithful), it has no double left (-Werror=double-promotion), it costs fewer
    instructions than the float64 build, and its flips against the float64 expert are counted
    with their margins (bench_embedded's record)."""
    from bench import bench_embedded as be
    from boostnet.controllers import make_expert, mpc_long_c

    sl = be.replay(6, expert="mpc_long")
    cl = be.context(sl)
    ctrl = make_expert(sl["expert"])
    idx, _, _ = mpc_long_c.solve_c(ctrl, sl["vc_v"], sl["il_a"], sl["vref_v"], cl)
    args = (ctrl, sl["vc_v"], sl["il_a"], sl["vref_v"], sl["g_s"], sl["vin_v"], sl["model"], sl["t_s"])
    p32 = embedded.long_expert_program(*args, float32=True)
    assert "MPC_LONG_FLOAT32" in p32.defines and "static const float BN_VC" in p32.glue
    assert "static const double" not in p32.glue
    rec = be._long_f32(ctrl, sl, cl, idx % 2, tmp_path, tc, reps=1)
    assert rec["equal_to_host_same_build"]
    fl = rec["flips_vs_host_f64"]
    assert fl["of"] == 6 and fl["n"] == len(fl["states"]) == len(fl["margins"])
    assert all(m < 1e-4 for m in fl["margins"])  # a flip only where the two costs (nearly) tie
    null = embedded.null_overhead(6, tmp_path / "null64", tc, "systick")
    r64 = embedded.run_program(embedded.long_expert_program(*args), tmp_path / "long64", tc, "systick")
    assert np.median(rec["counts"]) * 3 < np.median(embedded.instructions(r64, null))


def test_bad_input_is_one_line():
    r = subprocess.run(
        [sys.executable, "-m", "bench.bench_embedded", "--states", "0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and r.stderr.startswith("error: --states=0")
