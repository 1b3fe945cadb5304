#!/usr/bin/env python3
"""Mutation check: do the tests catch the defects they exist for? (issue #21; not part of CI)

Each mutant below is a hand-written, plausible small defect: a (file, exact old snippet, new
snippet) replacement (or several in the same file) plus the test selection that should catch it.
The working tree is never modified: the repository (tracked and untracked, not-ignored files) is
copied to a temporary folder, the unmutated copy's tests must pass first, then each mutant is
applied there alone, the selected tests run (``pytest -x -q -n 0 -p no:cacheprovider``, a time
limit per mutant), and the file is restored. A mutant is *killed* when a test fails (or the run
times out, or errors), *survived* when all selected tests pass.

Results: ``<out>/mutation.md`` and ``<out>/mutation.json`` (score, per-mutant outcome, the first
failing test, survivors). A snippet that is not found exactly once stops the run before anything
is executed.

    python tools/mutate.py [--out reports] [--only ID ...] [--timeout 300] [--no-x] [--list]

Run it niced on shared machines (``nice -n 10 make mutate``). It uses the interpreter it is run
with (the project's .venv) and no other dependency.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PLANT, MPC, METRICS, TRAINBR = (
    "boostnet/plant.py",
    "boostnet/controllers/mpc.py",
    "boostnet/metrics.py",
    "boostnet/learning/trainbr.py",
)
CLAIMS_CLOSED_LOOP = "boostnet/report/claims/closed_loop.py"
CLAIMS_COMPUTATION = "boostnet/report/claims/computation.py"
CLAIMS_DATA = "boostnet/report/claims/data.py"
CLAIMS_LOADS = "boostnet/report/claims/loads.py"
IO = "boostnet/artifact_io.py"

T_PLANT = ["tests/test_plant.py", "tests/test_plant_pwm.py"]
T_MPC = ["tests/test_mpc.py", "tests/test_mpc_scalar_oracle.py"]
T_METRICS = ["tests/test_metrics.py", "tests/test_metrics_segments.py"]
T_TRAINBR = ["tests/test_trainbr.py", "tests/test_trainbr_history.py"]
T_CLAIMS = ["tests/test_report_claims.py"]
T_IO = ["tests/test_artifact_io.py"]


@dataclass
class Mutant:
    id: str
    file: str
    edits: list[tuple[str, str]]
    tests: list[str]
    what: str
    issue21: bool = False
    result: dict = field(default_factory=dict)


M = Mutant
MUTANTS: list[Mutant] = [
    # --- the seven survivors of issue #21 (their selections start with the tests that missed them) ---
    M(
        "claims-better-than-pi-inverted",
        CLAIMS_CLOSED_LOOP,
        [("(not np.isfinite(b) or a < b)", "(not np.isfinite(b) or a > b)")],
        ["tests/test_report.py"] + T_CLAIMS,
        "better_than_pi: comparison a < b inverted",
        True,
    ),
    M(
        "io-direct-write",
        IO,
        [
            (
                """    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; artifacts are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path""",
                """    write(str(path))
    return path""",
            )
        ],
        ["tests/test_hardening.py::test_sigkill_mid_stage_leaves_no_corrupt_artifact"] + T_IO,
        "artifacts written directly, no temporary file and replace",
        True,
    ),
    M(
        "mpc-measured-v-in-iref",
        MPC,
        [
            (
                "        i, v = il_a[None, :], vc_v[None, :]\n",
                "        i, v = il_a[None, :], vc_v[None, :]\n        self._vmeas = vc_v[None, :]\n",
            ),
            (
                "            i_ref = self._i_ref(v, vref, ctx)",
                "            i_ref = self._i_ref(np.broadcast_to(getattr(self, '_vmeas', v), v.shape), vref, ctx)",
            ),
        ],
        T_MPC,
        "N >= 2: current reference from the measured v instead of the predicted v",
        True,
    ),
    M(
        "mpc-ties-to-on",
        MPC,
        [
            ("return (j_on < j_off).astype(np.float64)", "return (j_on <= j_off).astype(np.float64)"),
            (
                "best = np.argmin(self._costs(vc_v, il_a, vref_v, ctx), axis=0)",
                "best = (lambda c: c.shape[0] - 1 - np.argmin(c[::-1], axis=0))(self._costs(vc_v, il_a, vref_v, ctx))",
            ),
        ],
        T_MPC,
        "ties go to ON (fast path and enumeration)",
        True,
    ),
    M(
        "metrics-agreement-window-only",
        METRICS,
        [("        ag = AG[a:b]\n", "        ag = AG[a:b][w]\n")],
        T_METRICS,
        "mpc_agreement over the steady-window rows only",
        True,
    ),
    M(
        "trainbr-accept-5pct-rise",
        TRAINBR,
        [("if perf2 < perf:", "if perf2 < 1.05 * perf:")],
        T_TRAINBR,
        "LM accepts steps that raise F by up to 5 %",
        True,
    ),
    M(
        "trainbr-gamma-no-guard",
        TRAINBR,
        [
            (
                "lam = beta * np.clip(np.asarray(eig_jtj, dtype=np.float64), 0.0, None)\n    gamma =",
                "lam = beta * np.asarray(eig_jtj, dtype=np.float64)\n    gamma =",
            )
        ],
        T_TRAINBR,
        "gamma without the eigenvalue guard",
        True,
    ),
    # --- plant ---
    M(
        "plant-pwm-mixed-off-interval",
        PLANT,
        [
            (
                "i_new[idx], v_new[idx] = flow_off(i_m, v_m, t_s - tau_on, vs, ps, gs, js)",
                "i_new[idx], v_new[idx] = flow_off(i_m, v_m, tau_on, vs, ps, gs, js)",
            )
        ],
        T_PLANT,
        "mixed-duty batch: OFF part lasts d T instead of (1 - d) T",
    ),
    M(
        "plant-on-decay-uses-L",
        PLANT,
        [("a_v = np.exp(-g * tau / p.c_f)", "a_v = np.exp(-g * tau / p.l_h)")],
        T_PLANT,
        "ON mode: capacitor decay with L in place of C",
    ),
    M(
        "plant-dcm-full-period-decay",
        PLANT,
        [("v_end = v_star * np.exp(-g * (tau - t) / p.c_f)", "v_end = v_star * np.exp(-g * tau / p.c_f)")],
        T_PLANT,
        "DCM: decay over the whole interval, not the rest after the diode turned off",
    ),
    M(
        "plant-blocked-uses-off-voltage",
        PLANT,
        [("v_new = np.where(blocked, v_on, v_new)", "v_new = np.where(blocked, v_off, v_new)")],
        T_PLANT,
        "diode blocked at the period start: diode-conducting voltage used",
    ),
    M(
        "plant-off-input-term",
        PLANT,
        [("e2 = ve - (p21 * ie + p22 * ve)", "e2 = ve - (p21 * ie + p12 * ve)")],
        T_PLANT,
        "OFF mode: wrong matrix entry in the input term",
    ),
    # --- MPC ---
    M(
        "mpc-no-diode-in-prediction",
        MPC,
        [
            (
                "        i_off, v_off = off_block(i, v, 1, ctx.vin_v, m.table, ctx.model, ctx.g_s, ctx.t_s)\n",
                "        i_off, v_off = m.predict_off(i, v, ctx.vin_v)\n",
            )
        ],
        T_MPC,
        "the prediction ignores the diode: the conducting OFF map, current allowed below zero",
    ),
    M(
        "plant-off-block-no-reconduction",
        PLANT,
        [("    re = b < n\n", "    re = b < 0\n")],
        T_PLANT,
        "an OFF block never conducts again once the diode has blocked (v falls below Vin regardless)",
    ),
    M(
        "mpc-iref-no-lower-clip",
        MPC,
        [
            (
                "return np.minimum(np.maximum(self.k_a_per_v * (vref - v) + bias, 0.0), self.i_max_a)",
                "return np.minimum(self.k_a_per_v * (vref - v) + bias, self.i_max_a)",
            )
        ],
        T_MPC,
        "current reference may go negative",
    ),
    M(
        "mpc-feedforward-load-current",
        MPC,
        [("bias = v * v * ctx.g_s / ctx.vin_v if", "bias = v * ctx.g_s if")],
        T_MPC,
        "load feed-forward: output current instead of input current",
    ),
    M(
        "mpc-last-move",
        MPC,
        [
            (
                "return (best % 2).astype(np.float64)",
                "return (best // 2 ** (self.horizon - 1)).astype(np.float64)",
            )
        ],
        T_MPC,
        "enumeration returns the last move of the best sequence",
    ),
    M(
        "mpc-terminal-cost-only",
        MPC,
        [("cost = np.concatenate([cost + c_off, cost + c_on])", "cost = np.concatenate([c_off, c_on])")],
        T_MPC,
        "enumeration: only the last step's cost counts",
    ),
    # --- metrics ---
    M(
        "metrics-settling-off-by-one",
        METRICS,
        [("_last_true(outside) + 1, 0)", "_last_true(outside), 0)")],
        T_METRICS,
        "settling time starts at the last outside sample",
    ),
    M(
        "metrics-ripple-with-drift",
        METRICS,
        [("resid = vo - np.outer(to, slope_o)", "resid = vo")],
        T_METRICS,
        "ripple with the drift left in (issue 16: 3 mV of ripple plus 1 V/s read as 12.8 mV)",
    ),
    M(
        "metrics-switching-no-preceding-sample",
        METRICS,
        [("g0 = max(a + L - m - 1, 0)", "g0 = max(a + L - m, 0)")],
        T_METRICS,
        "switching frequency misses a turn-on into the window's first sample",
    ),
    M(
        "metrics-iae-mean",
        METRICS,
        [('out["iae_vs"] = _msum(np.abs(e), fe) * T', 'out["iae_vs"] = _mmean(np.abs(e), fe) * T')],
        T_METRICS,
        "IAE as a mean instead of a sum",
    ),
    M(
        "metrics-sse-whole-segment",
        METRICS,
        [
            (
                'out["steady_state_error_v"] = np.where(whole, _mmean(e[w], fe[w]), np.nan)',
                'out["steady_state_error_v"] = np.where(whole, _mmean(e, fe), np.nan)',
            )
        ],
        T_METRICS,
        "steady-state error over the segment",
    ),
    M(
        "metrics-duty-whole-segment",
        METRICS,
        [('out["duty_mean"] = _mmean(sw, np.isfinite(sw))', 'out["duty_mean"] = _mmean(s, np.isfinite(s))')],
        T_METRICS,
        "duty mean over the segment",
    ),
    # --- trainbr ---
    M(
        "trainbr-mu-not-decreased",
        TRAINBR,
        [("mu = max(mu * self.mu_dec, MU_FLOOR)", "mu = max(mu, MU_FLOOR)")],
        T_TRAINBR,
        "mu not decreased after an accepted step",
    ),
    M(
        "trainbr-beta-no-floor",
        TRAINBR,
        [
            (
                "beta_new = max(n_errors - gamma, 1.0) / (2.0 * e_d)",
                "beta_new = (n_errors - gamma) / (2.0 * e_d)",
            )
        ],
        T_TRAINBR,
        "beta without the N - gamma >= 1 guard",
    ),
    M(
        "trainbr-stale-objective",
        TRAINBR,
        [
            (
                (
                    "            gamma, alpha, beta = evidence_update(eig, e_d, e_w, alpha, beta, n)\n"
                    "            perf = beta * e_d + alpha * e_w\n"
                ),
                "            gamma, alpha, beta = evidence_update(eig, e_d, e_w, alpha, beta, n)\n",
            )
        ],
        T_TRAINBR,
        "F not recomputed after the alpha/beta update (next acceptance test uses a stale F)",
    ),
    M(
        "trainbr-lm-no-alpha",
        TRAINBR,
        [("A.diagonal().add_(mu + alpha)", "A.diagonal().add_(mu)")],
        T_TRAINBR,
        "LM matrix without the alpha I term",
    ),
    M(
        "trainbr-alpha-factor",
        TRAINBR,
        [("alpha_new = gamma / (2.0 * e_w)", "alpha_new = gamma / e_w")],
        T_TRAINBR,
        "alpha = gamma / E_W (factor 2 lost)",
    ),
    # --- claims ---
    M(
        "claims-rows-at-least",
        CLAIMS_DATA,
        [("if want is not None and rows != want:", "if want is not None and rows < want:")],
        T_CLAIMS,
        "dataset_rows: a data set larger than the configured one passes as setup",
    ),
    M(
        "claims-balance-named-class",
        CLAIMS_DATA,
        [("minority = min(on, 100.0 - on)", "minority = on")],
        T_CLAIMS,
        "class_balance: ON share taken as minority",
    ),
    M(
        "claims-split-train-only",
        CLAIMS_DATA,
        [
            (
                'dev = max(abs(pct[k] - PAPER["split_pct"][k]) for k in PAPER["split_pct"])',
                'dev = abs(pct["train"] - PAPER["split_pct"]["train"])',
            )
        ],
        T_CLAIMS,
        "split: only the train share checked",
    ),
    M(
        "claims-settle-one-sided",
        CLAIMS_CLOSED_LOOP,
        [('if abs(t - PAPER["settle_ms"]) <= tol:', 'if t <= PAPER["settle_ms"] + tol:')],
        T_CLAIMS,
        "settle: one-sided tolerance",
    ),
    M(
        "claims-reconnect-absolute-tol",
        CLAIMS_LOADS,
        [
            (
                "ok_out = np.isfinite(i_out) and abs(i_out - target) <= tol * target",
                "ok_out = np.isfinite(i_out) and abs(i_out - target) <= tol",
            )
        ],
        T_CLAIMS,
        "reconnect: relative tolerance used as amperes",
    ),
    M(
        "claims-double-wrong-event",
        CLAIMS_LOADS,
        [("        pred=lambda a, b: b < a,\n", "        pred=lambda a, b: b > a,\n")],
        T_CLAIMS,
        "double: looks for a load decrease",
    ),
    M(
        "claims-pi-overshoot-no-margin",
        CLAIMS_CLOSED_LOOP,
        [("os_pi >= os_ann + m", "os_pi >= os_ann")],
        T_CLAIMS,
        "pi_overshoot: margin dropped",
    ),
    M(
        "imitation-settling-without-floor",
        "boostnet/imitation.py",
        [("allow = y * m.settling_rel + m.settling_abs_s", "allow = y * m.settling_rel")],
        ["tests/test_imitation.py", *T_CLAIMS],
        "imitation: the settling margin without its 1 ms floor (a step the expert rides out)",
    ),
    M(
        "claims-like-mpc-unweighted",
        CLAIMS_CLOSED_LOOP,
        [("w = sc.segment_end(g) - sc.segment_start(g)", "w = 1.0")],
        T_CLAIMS,
        "like_mpc: agreement averaged over segments, not weighted by duration",
    ),
    M(
        "claims-fsw-no-regulation-filter",
        CLAIMS_CLOSED_LOOP,
        [
            (
                "if not (np.isfinite(e) and abs(e) <= cx.band * abs(cx.ev.vref(s, g))):",
                "if not np.isfinite(e):",
            )
        ],
        T_CLAIMS,
        "fsw: segments where the ANN does not regulate counted",
    ),
    M(
        "claims-computation-either",
        CLAIMS_COMPUTATION,
        [("    if cheaper_ops and cheaper_c:\n", "    if cheaper_ops or cheaper_c:\n")],
        T_CLAIMS,
        "computation: cheaper in one measure suffices",
    ),
    # --- artifact I/O ---
    M(
        "io-temp-left-on-failure",
        IO,
        [("        if os.path.exists(tmp):\n            os.unlink(tmp)\n", "")],
        T_IO,
        "a failed write leaves its temporary file",
    ),
    M(
        "io-no-chmod",
        IO,
        [
            (
                "        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; artifacts are ordinary files\n",
                "",
            )
        ],
        T_IO,
        "artifacts keep mkstemp's 0600 mode",
    ),
    M(
        "io-cleanup-on-exception-only",
        IO,
        [("    except BaseException:\n", "    except Exception:\n")],
        T_IO,
        "^C (KeyboardInterrupt) during a write leaves the temporary file",
    ),
    M(
        "io-json-unsorted",
        IO,
        [("sort_keys=True", "sort_keys=False")],
        T_IO,
        "JSON key order follows insertion order",
    ),
    # --- issue 30: mutants that survived the targeted tests and the whole suite; each has its test ---
    M(
        "issue30-blocking-as-long-as-horizon-refused",
        "boostnet/pipeline/settings.py",
        [("        if len(ex.blocking) > ex.horizon:", "        if len(ex.blocking) >= ex.horizon:")],
        ["tests/test_mpc_long.py::test_a_blocking_list_as_long_as_the_horizon_is_accepted"],
        "settings: a blocking list as long as the horizon refused (> became >=)",
    ),
    M(
        "issue30-disconnect-without-diverged-guard",
        CLAIMS_LOADS,
        [
            (
                """    if ev.diverged(c, sc):
        return False, f"{c} diverges"
""",
                "",
            )
        ],
        [
            "tests/test_report_claims.py::test_the_disconnect_claim_is_not_reproduced_when_the_ann_diverges_on_its_scenario"
        ],
        "claims: the transient rule (c_disconnect, c_double, the reconnect) without its diverged guard",
    ),
    M(
        "issue30-blocked-split-val-by-test-fraction",
        "boostnet/learning/split.py",
        [
            (
                """        cut = np.cumsum([sizes["train"], sizes["val"]])
        return dict(zip(PARTS""",
                """        cut = np.cumsum([sizes["train"], sizes["test"]])
        return dict(zip(PARTS""",
            )
        ],
        ["tests/test_learning_stages.py::test_the_blocked_split_sizes_validation_by_its_own_fraction"],
        "blocked split: the validation block sized by the test fraction",
    ),
    M(
        "issue30-swept-paths-group-not-per-job",
        "boostnet/pipeline/callbacks.py",
        [('in swept or "paths" in swept or any(', "in swept or any(")],
        ["tests/test_pipeline_layer.py::test_a_swept_paths_group_gives_each_job_its_own_folders"],
        "IsolatedJobs: a swept paths group no longer per job",
    ),
    M(
        "issue30-deploy-ignores-per-call",
        "boostnet/export/deploy.py",
        [
            (
                'c["n_disagreements_beyond_rounding"] == 0 and c.get("per_call_equals_batch", True) for c in ran',
                'c["n_disagreements_beyond_rounding"] == 0 for c in ran',
            )
        ],
        [
            "tests/test_export.py::test_deploy_does_not_pass_when_the_per_call_entry_points_disagree_with_the_batch"
        ],
        "export.deploy: passed ignores per_call_equals_batch",
    ),
    M(
        "issue30-has-timing-ignores-lists",
        "boostnet/pipeline/lineage.py",
        [("    return isinstance(obj, list) and any(_has_timing(v) for v in obj)", "    return False")],
        ["tests/test_lineage.py::test_timing_fields_inside_lists_are_masked_from_the_lineage_hash"],
        "lineage._has_timing ignores lists (the contract: any field)",
    ),
    M(
        "issue30-long-cache-ignores-g",
        "boostnet/controllers/mpc_long.py",
        [
            (
                'if self._maps is not None and np.array_equal(self._maps["g"], ctx.g_s):',
                "if self._maps is not None:",
            )
        ],
        ["tests/test_mpc_long.py::test_the_long_expert_decides_after_a_load_step_as_a_fresh_controller_does"],
        "long expert: the block-map cache ignores the load conductance g",
    ),
    M(
        "issue30-drift-second-half-from-h",
        "boostnet/metrics.py",
        [
            (
                "    return (vw[mw - h :].mean(axis=0) - vw[:h].mean(axis=0)) / dt",
                "    return (vw[h:].mean(axis=0) - vw[:h].mean(axis=0)) / dt",
            )
        ],
        ["tests/test_metrics.py::test_half_slope_of_a_ramp_is_its_slope_for_odd_and_even_windows"],
        "drift: the window's second half taken from h (an odd window's middle sample counted in it)",
    ),
    M(
        "issue30-bnb-prunes-equal-bounds",
        "boostnet/controllers/mpc_long.c",
        [("if (S->found && key[b] > S->best)", "if (S->found && key[b] >= S->best)")],
        ["tests/test_mpc_long_c.py::test_bnb_keeps_subtrees_whose_bound_equals_the_incumbent"],
        "C branch and bound: a subtree whose bound equals the incumbent is pruned (ties dropped)",
    ),
]


def check_snippets(mutants, root: Path) -> None:
    problems = []
    ids = [m.id for m in mutants]
    if len(set(ids)) != len(ids):
        problems.append("duplicate mutant ids")
    for m in mutants:
        text = (root / m.file).read_text()
        for old, new in m.edits:
            n = text.count(old)
            if n != 1:
                problems.append(f"{m.id}: snippet found {n} times in {m.file}: {old[:60]!r}")
            if old == new:
                problems.append(f"{m.id}: the replacement equals the snippet")
        for t in m.tests:
            if not (root / t.split("::")[0]).is_file():
                problems.append(f"{m.id}: no test file {t}")
    if problems:
        sys.exit("mutate.py: refusing to run:\n  " + "\n  ".join(problems))


def copy_tree(src: Path, dst: Path) -> None:
    """Tracked and untracked-but-not-ignored files (what the working tree holds), never .venv."""
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=src,
        check=True,
        capture_output=True,
    ).stdout.decode()
    for rel in filter(None, out.split("\0")):
        p = src / rel
        if rel.split("/")[0] == ".venv" or p.is_symlink() or not p.is_file():
            continue
        (dst / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(p, dst / rel)


def run_tests(work: Path, tests: list[str], timeout: float, stop_first: bool) -> dict:
    cmd = [sys.executable, "-m", "pytest", *tests, "-q", "-n", "0", "-p", "no:cacheprovider"]
    cmd += ["-x"] if stop_first else []
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PYTHONHASHSEED="0")
    env.pop("PYTHONPATH", None)
    t0 = time.monotonic()
    # own session: on a timeout the whole process group (pytest and what its tests started) is ended
    proc = subprocess.Popen(
        cmd,
        cwd=work,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        rc = None
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, flags=re.MULTILINE)
    tail = [ln for ln in out.strip().splitlines() if ln.strip()][-1:] or [""]
    return {"rc": rc, "seconds": round(time.monotonic() - t0, 1), "failed": failed, "summary": tail[0]}


def outcome(r: dict) -> str:
    if r["rc"] == 0:
        return "survived"
    if r["rc"] is None:
        return "killed (timeout)"
    if r["rc"] == 1:
        return "killed"
    return f"killed (pytest exit {r['rc']})"


def write_reports(out: Path, mutants, baseline: dict, started: float, args) -> tuple[Path, Path]:
    done = [m for m in mutants if m.result]
    killed = [m for m in done if m.result["outcome"] != "survived"]
    survivors = [m for m in done if m.result["outcome"] == "survived"]
    score = 100.0 * len(killed) / len(done) if done else float("nan")
    total = round(time.monotonic() - started, 1)
    data = {
        "score_pct": round(score, 1),
        "mutants": len(done),
        "killed": len(killed),
        "survived": len(survivors),
        "survivors": [m.id for m in survivors],
        "seconds": total,
        "baseline": baseline,
        "python": sys.executable,
        "timeout_s": args.timeout,
        "stop_at_first_failure": not args.no_x,
        "results": [
            {
                "id": m.id,
                "file": m.file,
                "what": m.what,
                "issue21": m.issue21,
                "tests": m.tests,
                "edits": [{"old": o, "new": n} for o, n in m.edits],
                **m.result,
            }
            for m in done
        ],
    }
    out.mkdir(parents=True, exist_ok=True)
    pj = out / "mutation.json"
    pj.write_text(json.dumps(data, indent=2) + "\n")
    lines = [
        "# Mutation check",
        "",
        (
            f"Score: **{len(killed)} / {len(done)} killed ({score:.1f} %)**; {len(survivors)} survived. "
            f"Run time {total:.0f} s (baseline {baseline.get('seconds', 0):.0f} s), time limit {args.timeout:.0f} s "
            f"per mutant, pytest `-q -n 0 -p no:cacheprovider{'' if args.no_x else ' -x'}` on the mutant's test "
            "selection, in a temporary copy of the repository (tools/mutate.py)."
        ),
        "",
    ]
    if survivors:
        lines += ["## Survivors", ""] + [f"- `{m.id}` ({m.file}): {m.what}" for m in survivors] + [""]
    lines += [
        "## All mutants",
        "",
        "| mutant | file | defect | outcome | first failing test | s |",
        "|---|---|---|---|---|---:|",
    ]
    for m in done:
        r = m.result
        first = r["failed"][0] if r["failed"] else ("—" if r["outcome"] == "survived" else r["summary"])
        mark = " (#21)" if m.issue21 else ""
        lines.append(
            f"| `{m.id}`{mark} | {m.file} | {m.what} | {r['outcome']} | `{first}` | {r['seconds']:.0f} |"
        )
    pm = out / "mutation.md"
    pm.write_text("\n".join(lines) + "\n")
    return pm, pj


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", type=Path, default=ROOT / "reports", help="folder for mutation.md / mutation.json"
    )
    ap.add_argument("--only", nargs="+", metavar="ID", help="run these mutants only")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant (default 300)")
    ap.add_argument(
        "--no-x", action="store_true", help="run every selected test (list all failures) instead of -x"
    )
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = ap.parse_args(argv)

    mutants = MUTANTS
    if args.only:
        unknown = sorted(set(args.only) - {m.id for m in MUTANTS})
        if unknown:
            sys.exit(f"mutate.py: unknown mutant{'' if len(unknown) == 1 else 's'} {unknown}")
        mutants = [m for m in MUTANTS if m.id in args.only]
    check_snippets(mutants, ROOT)
    if args.list:
        for m in mutants:
            print(f"{m.id:40s} {m.file:32s} {m.what}")
        return 0

    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="boostnet-mutate-") as tmp:
        work = Path(tmp) / "repo"
        copy_tree(ROOT, work)
        where = subprocess.run(
            [sys.executable, "-c", "import boostnet; print(boostnet.__file__)"],
            check=False,
            cwd=work,
            capture_output=True,
            text=True,
            env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"),
        )
        if not where.stdout.strip().startswith(str(work)):
            sys.exit(
                f"mutate.py: in the copy, boostnet imports from {where.stdout.strip() or where.stderr!r}"
            )
        selection = list(dict.fromkeys(t for m in mutants for t in m.tests))
        print(f"baseline: {len(selection)} test selections, unmutated copy in {work}", flush=True)
        baseline = run_tests(work, selection, timeout=max(args.timeout, 1800.0), stop_first=False)
        baseline["tests"] = selection
        if baseline["rc"] != 0:
            print(f"baseline failed ({baseline['summary']}): {baseline['failed'][:5]}", file=sys.stderr)
            return 2
        print(f"baseline passed in {baseline['seconds']:.0f} s: {baseline['summary']}", flush=True)
        for n, m in enumerate(mutants, 1):
            path = work / m.file
            original = path.read_text()
            text = original
            for old, new in m.edits:
                text = text.replace(old, new, 1)
            path.write_text(text)
            try:
                r = run_tests(work, m.tests, args.timeout, stop_first=not args.no_x)
            finally:
                path.write_text(original)
            r["outcome"] = outcome(r)
            m.result = r
            first = r["failed"][0] if r["failed"] else r["summary"]
            print(
                f"[{n:2d}/{len(mutants)}] {m.id:40s} {r['outcome']:18s} {r['seconds']:6.1f} s  {first}",
                flush=True,
            )
    pm, pj = write_reports(args.out, mutants, baseline, started, args)
    done = [m for m in mutants if m.result]
    killed = sum(m.result["outcome"] != "survived" for m in done)
    print(f"score {killed}/{len(done)} = {100.0 * killed / len(done):.1f} %  ->  {pm}, {pj}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
