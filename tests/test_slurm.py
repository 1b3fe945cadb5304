"""SLURM for real: a scale=ci pipeline sweep through hydra/launcher=slurm, against the joblib launcher.

Needs a running cluster: `make slurm-up` (tools/slurm_cluster.py, root, Debian's slurm-wlm and
munge) or a real one (SLURM_CONF, sbatch on PATH). Without one the test skips with the reason;
with BOOSTNET_REQUIRE_SLURM=1 (CI) that reason is a failure instead. Both sweeps are the same
`make pipeline-sweep` of two points (plant.c_f=0.09,0.11), every stage one job array: 12 SLURM
jobs, each of which must end COMPLETED with exit code 0:0 as SLURM itself records it (sacct where
accounting runs, else the jobcomp/filetxt file that slurmctld writes at each job's end). Then the
collected results and every per-point artifact must equal the joblib sweep's, timing aside.

search.n_jobs=2 (the default) in both sweeps, cpus_per_task=2 under SLURM: under the joblib launcher
a stage runs in a loky worker, where joblib once turned the search's nested Parallel into threads,
and the MLP's convergence flag (read from sklearn's process-wide warnings) then differed between
the launchers (search/results.parquet, train/mlp/metrics.json). This test found it; the fits now
run in processes and the capture is serialised (tests/test_mlp.py). About 3 minutes on 2 cores.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from .stagehelp import ROOT

pytestmark = pytest.mark.slurm

REQUIRE = os.environ.get("BOOSTNET_REQUIRE_SLURM") == "1"
POINTS = "plant.c_f=0.09,0.11"
N_POINTS = 2
STAGES = ("simulate", "split", "search", "train", "evaluate", "report")
# One evaluate scenario and one restart: the launchers' equality does not need more (about 1 min less)
ARGS = (
    "scale=ci search.hidden=[2,4] search.seeds=1 search.n_jobs=2 train.restarts=1 "
    "evaluate.scenarios=[paper_load_double]"
)
SLURM_ARGS = "hydra.launcher.cpus_per_task=2 hydra.launcher.mem_gb=2 hydra.launcher.timeout_min=15"
SWEEP_TIMEOUT_S = 900


def unavailable(reason: str):
    if REQUIRE:
        pytest.fail(f"BOOSTNET_REQUIRE_SLURM=1 but {reason}", pytrace=False)
    pytest.skip(reason)


def slurm_env() -> dict:
    """The environment whose SLURM_CONF reaches a cluster that answers; else skip (fail under REQUIRE)."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    local = Path(os.environ.get("SLURM_DIR") or ROOT / ".slurm") / "slurm.conf"
    if "SLURM_CONF" not in env and local.is_file():
        env["SLURM_CONF"] = str(local)
    for exe in ("sbatch", "sinfo", "scontrol", "scancel"):
        if shutil.which(exe) is None:
            unavailable(
                f"no `{exe}` on PATH (apt-get install -y slurm-wlm munge, then `make slurm-up` as root)"
            )
    try:
        import hydra_plugins.hydra_submitit_launcher  # noqa: F401
    except ImportError:
        unavailable("hydra-submitit-launcher is not installed")
    ctld = controller(Path(env.get("SLURM_CONF", "/etc/slurm/slurm.conf")))
    root = "" if os.geteuid() == 0 else f" (it needs root; this is uid {os.geteuid()})"
    if ctld is not None:  # a closed port answers at once; sinfo would retry for 10 s
        try:
            socket.create_connection(ctld, timeout=3).close()
        except OSError as e:
            unavailable(
                f"no slurmctld answers at {ctld[0]}:{ctld[1]} (SLURM_CONF={env.get('SLURM_CONF', 'unset')}: "
                f"{e.strerror or e}): run `make slurm-up`{root}"
            )
    try:
        r = subprocess.run(
            ["sinfo", "-h", "-o", "%a %T"], env=env, capture_output=True, text=True, timeout=15
        )
    except subprocess.TimeoutExpired:
        unavailable("sinfo did not answer within 15 s")
    if r.returncode != 0 or not r.stdout.strip():
        said = (r.stderr or r.stdout).strip().splitlines()
        unavailable(
            f"no SLURM cluster answers (SLURM_CONF={env.get('SLURM_CONF', 'unset')}: "
            f"{said[-1][:160] if said else 'sinfo printed nothing'}): run `make slurm-up`{root}"
        )
    return env


def controller(conf: Path) -> tuple[str, int] | None:
    """slurmctld's host and port from slurm.conf (SlurmctldHost, SlurmctldPort); None without a readable file."""
    try:
        text = conf.read_text()
    except OSError:
        return None
    keys = {}
    for line in text.splitlines():
        k, _, v = line.split("#", 1)[0].strip().partition("=")
        keys.setdefault(k.strip().lower(), v.strip())
    host = keys.get("slurmctldhost") or keys.get("controlmachine")
    if not host:
        return None
    m = re.fullmatch(r"([^(\s]+)(?:\(([^)]+)\))?", host)
    port = keys.get("slurmctldport", "6817").split("-")[0]
    return ((m.group(2) or m.group(1)) if m else host, int(port) if port.isdigit() else 6817)


def slurm_config(env: dict) -> dict:
    out = subprocess.run(["scontrol", "show", "config"], env=env, capture_output=True, text=True, check=True)
    return dict(
        (k.strip(), v.strip()) for k, _, v in (line.partition("=") for line in out.stdout.splitlines()) if _
    )


def final_states(env: dict, conf: dict, ids: list[str]) -> dict[str, dict]:
    """SLURM's own record of each finished job: {"<array>_<task>": {name, state, exit, elapsed}}."""
    if conf.get("AccountingStorageType", "accounting_storage/none") != "accounting_storage/none":
        out = subprocess.run(
            [
                "sacct",
                "-X",
                "-P",
                "-n",
                "-o",
                "JobID,JobName,State,ExitCode,Elapsed",
                *(f"-j{i}" for i in ids),
            ],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        rows = [line.split("|") for line in out.splitlines() if line.strip()]
        return {r[0]: {"name": r[1], "state": r[2], "exit": r[3], "elapsed": r[4]} for r in rows}
    records = {}
    for line in Path(conf["JobCompLoc"]).read_text().splitlines():
        f = dict(tok.split("=", 1) for tok in line.split() if "=" in tok)
        key = f"{f['ArrayJobId']}_{f['ArrayTaskId']}" if f.get("ArrayJobId") else f.get("JobId")
        try:
            elapsed = f"{(pd.Timestamp(f['EndTime']) - pd.Timestamp(f['StartTime'])).total_seconds():.0f}s"
        except (KeyError, ValueError):
            elapsed = ""
        if key not in ids:
            continue
        records[key] = {
            "name": f.get("Name"),
            "state": f.get("JobState"),
            "exit": f.get("ExitCode"),
            "elapsed": elapsed,
        }
    return records


def submitted(sweep: Path) -> list[str]:
    """The SLURM array tasks the sweep submitted ("<array>_<task>"; submitit's folders), in order."""
    return sorted(
        (d.name for d in (sweep / ".submitit").glob("*") if re.fullmatch(r"\d+_\d+", d.name)),
        key=lambda s: tuple(map(int, s.split("_"))),
    )


def pipeline_sweep(sweep: Path, launcher: str, env: dict, extra: str = "", conf: dict | None = None):
    """`make pipeline-sweep` of POINTS into ``sweep``: (exit status, wall time, command and log tail).

    With ``conf`` (a SLURM sweep) SLURM's records are polled meanwhile: a job that ended other than
    COMPLETED stops make at once. Without slurmdbd submitit cannot learn that a job died without a
    result (a stage refusing its config exits 2: no result pickle) and would wait forever.
    Past SWEEP_TIMEOUT_S make is killed too; the sweep's jobs are then cancelled.
    """
    cmd = [
        "make",
        "--no-print-directory",
        "-o",
        ".venv/.installed",
        f"PY={sys.executable}",
        "pipeline-sweep",
        f"LAUNCHER={launcher}",
        f"PIPELINE_SWEEP_DIR={sweep}",
        f"SWEEP={POINTS}",
        f"ARGS={ARGS} {extra}".strip(),
    ]
    log = sweep.parent / f"{launcher}.log"
    t0 = time.monotonic()
    rc = None
    with log.open("w") as fh:
        p = subprocess.Popen(
            cmd, cwd=ROOT, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
        )
        while rc is None:
            try:
                rc = p.wait(timeout=3)
            except subprocess.TimeoutExpired:
                ids = submitted(sweep) if conf else []
                states = final_states(env, conf, ids) if ids else {}
                bad = {
                    i: states[i]["state"] for i in ids if i in states and states[i]["state"] != "COMPLETED"
                }
                if bad or time.monotonic() - t0 > SWEEP_TIMEOUT_S:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()
                    rc = f"stopped: jobs ended {bad}" if bad else f"killed after {SWEEP_TIMEOUT_S} s"
                    jobs = sorted({i.split("_")[0] for i in submitted(sweep)})
                    if jobs:
                        subprocess.run(["scancel", *jobs], env=env, check=False)
    wall = time.monotonic() - t0
    return rc, wall, f"{' '.join(cmd)}: {rc} after {wall:.0f} s\n{log.read_text()[-4000:]}"


def _artifact_diff():
    """tools/artifact_diff.py (a script, not a package): its tree listing and timing-aware compare."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("artifact_diff", ROOT / "tools" / "artifact_diff.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def collected(sweep: Path) -> tuple[pd.DataFrame, dict]:
    """The collected table without the documented timing fields (tools/artifact_diff.py's TIMING:
    a row whose metric ends in one, e.g. the report's train.<model>.fit_time_s), and info.json."""
    table = pd.read_parquet(sweep / "collect" / "sweep.parquet")
    timing = table["metric"].map(lambda m: m.rsplit(".", 1)[-1] in _artifact_diff().TIMING)
    info = json.loads((sweep / "collect" / "info.json").read_text())
    info.pop("sweep_dir")  # the folder's own path
    return table[~timing].reset_index(drop=True), info


def test_pipeline_sweep_on_slurm_equals_joblib(tmp_path):
    env = slurm_env()
    conf = slurm_config(env)
    acct = conf.get("AccountingStorageType", "accounting_storage/none") != "accounting_storage/none"
    if not acct and conf.get("JobCompType") != "jobcomp/filetxt":
        unavailable(
            f"the cluster records no final job states: AccountingStorageType={conf.get('AccountingStorageType')}, "
            f"JobCompType={conf.get('JobCompType')} (expected slurmdbd accounting or jobcomp/filetxt)"
        )
    on_slurm, on_joblib = tmp_path / "slurm" / "sweep", tmp_path / "joblib" / "sweep"
    on_slurm.parent.mkdir()
    on_joblib.parent.mkdir()
    rc, wall_slurm, said = pipeline_sweep(on_slurm, "slurm", env, SLURM_ARGS, conf)

    ids = submitted(on_slurm)
    deadline = time.monotonic() + 30  # slurmctld writes a job's record as the job ends, after its result
    while not set(ids) <= (states := final_states(env, conf, ids)).keys() and time.monotonic() < deadline:
        time.sleep(1)
    lines = [
        f"{i:>8s} {states.get(i, {}).get('name', '?'):9s} {states.get(i, {}).get('state', 'NO RECORD'):10s} "
        f"exit {states.get(i, {}).get('exit', '?'):4s} {states.get(i, {}).get('elapsed', '')}"
        for i in ids
    ]
    source = "sacct" if acct else f"jobcomp/filetxt {conf['JobCompLoc']}"
    report = f"SLURM's final job states ({source}); sweep {wall_slurm:.0f} s:\n" + "\n".join(lines)
    print(report)
    assert rc == 0, f"{said}\n{report}"
    assert len(ids) == len(STAGES) * N_POINTS, report
    assert sorted(states[i]["name"] for i in ids) == sorted(STAGES * N_POINTS), report
    assert all(states[i]["state"] == "COMPLETED" and states[i]["exit"] == "0:0" for i in ids), report

    rc, wall_joblib, said = pipeline_sweep(on_joblib, "joblib", env)
    assert rc == 0, said
    print(f"wall time: slurm {wall_slurm:.0f} s, joblib {wall_joblib:.0f} s")

    table_s, info_s = collected(on_slurm)
    table_j, info_j = collected(on_joblib)
    assert info_s == info_j and len(info_s["jobs"]) == N_POINTS and not info_s["empty"]
    assert len(table_s) > 0
    pd.testing.assert_frame_equal(table_s, table_j)

    points = sorted(p.name for p in on_slurm.iterdir() if (p / ".hydra").is_dir())
    assert points == sorted(p.name for p in on_joblib.iterdir() if (p / ".hydra").is_dir())
    assert len(points) == N_POINTS
    diff = _artifact_diff()  # timing.json skipped whole; its TIMING keys (JSON) and columns (Parquet)
    for point in points:
        for part in ("data", "reports"):
            a, b = diff.files(on_slurm / point / part), diff.files(on_joblib / point / part)
            assert a and a.keys() == b.keys(), (
                f"{point}/{part}: {sorted(a.keys() ^ b.keys()) or 'no artifacts'}"
            )
            differ = [k for k in a if not diff.same_but_timing(a[k], b[k])]
            assert not differ, f"{point}/{part}: differ beyond timing between slurm and joblib: {differ}"


@pytest.fixture
def slurm_tool():
    import importlib.util

    spec = importlib.util.spec_from_file_location("slurm_cluster", ROOT / "tools" / "slurm_cluster.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _layout(mod, tmp_path):
    lay = mod.Layout(tmp_path / "slurm")
    lay.munge.mkdir(parents=True)
    return lay


def test_a_planted_slurm_conf_link_is_refused_not_written_through(slurm_tool, tmp_path, monkeypatch):
    lay = _layout(slurm_tool, tmp_path)
    target = tmp_path / "etc_file"
    target.write_text("precious")
    lay.conf.symlink_to(target)
    hw = dict(CPUs=2, Boards=1, SocketsPerBoard=1, CoresPerSocket=2, ThreadsPerCore=1, RealMemory=1000)
    monkeypatch.setattr(slurm_tool, "hardware", lambda: hw)
    with pytest.raises(slurm_tool.Failure, match="symbolic link"):
        slurm_tool.write_conf(lay, 6817, 6818)
    assert target.read_text() == "precious"


def test_a_munge_key_link_to_a_missing_path_creates_nothing(slurm_tool, tmp_path):
    lay = _layout(slurm_tool, tmp_path)
    missing = tmp_path / "nowhere" / "key"
    missing.parent.mkdir()
    lay.key.symlink_to(missing)
    with pytest.raises(slurm_tool.Failure, match="symbolic link"):
        slurm_tool.write_key(lay)
    assert not missing.exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_a_world_readable_key_of_another_user_is_refused(slurm_tool, tmp_path):
    lay = _layout(slurm_tool, tmp_path)
    lay.key.write_bytes(b"k" * 64)
    os.chown(lay.key, 12345, 12345)
    lay.key.chmod(0o644)
    with pytest.raises(slurm_tool.Failure, match="owned by uid 12345 with mode 0644"):
        slurm_tool.write_key(lay)
    assert lay.key.read_bytes() == b"k" * 64


def test_a_world_readable_key_is_refused(slurm_tool, tmp_path):
    lay = _layout(slurm_tool, tmp_path)
    lay.key.write_bytes(b"k" * 64)
    lay.key.chmod(0o644)
    with pytest.raises(slurm_tool.Failure, match="mode 0644"):
        slurm_tool.write_key(lay)


def test_munged_is_started_without_force(slurm_tool, tmp_path, monkeypatch):
    lay = _layout(slurm_tool, tmp_path)
    seen = []

    def fake_run(cmd, **kw):
        seen.append(cmd)
        return subprocess.CompletedProcess(cmd, 1, "", "stop here")

    monkeypatch.setattr(slurm_tool, "tool", lambda name: name)
    monkeypatch.setattr(slurm_tool.subprocess, "run", fake_run)
    name, comm, pid, log = lay.daemons[0]
    with pytest.raises(slurm_tool.Failure):
        slurm_tool.start(lay, name, comm, pid, log)
    assert seen and seen[0][0] == "munged" and "--force" not in seen[0]
