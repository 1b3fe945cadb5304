"""A single-node SLURM cluster on this machine, for trying hydra/launcher=slurm for real.

usage: python tools/slurm_cluster.py up|down|status [--dir DIR]

up      write a munge key and slurm.conf (this machine's CPUs and memory, from `slurmd -C`) into
        DIR, start munged, slurmctld and slurmd, wait until `sinfo` shows the node idle. Already
        running: says so. A daemon that died is started again with the files already in DIR.
down    cancel the cluster's jobs, stop slurmd, slurmctld and munged by their pid files in DIR.
status  one line per daemon and the node's state; exit 0 when the cluster is up, 3 when not.

DIR: --dir, else $SLURM_DIR, else .slurm/ in the repository root. The clients (sbatch, sinfo,
sacct, submitit) find the cluster through SLURM_CONF=DIR/slurm.conf; `up` prints the line.
Needs root and the Debian packages: apt-get update && apt-get install -y slurm-wlm munge.
Ports: $SLURM_CTLD_PORT (6817) and $SLURM_SLURMD_PORT (6818).

No cgroups (containers): proctrack/linuxproc, task/none. No slurmdbd: accounting_storage/none,
and each finished job's final state goes to DIR/jobcomp.txt (jobcomp/filetxt), which
`sacct --completion` reads. Every failure is one line on stderr and exit 1 (2 for bad usage).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SBIN = ("/usr/sbin", "/sbin", "/usr/local/sbin")
INSTALL = "apt-get update && apt-get install -y slurm-wlm munge"
CLUSTER = "boostnet"
NODE = "localhost"
PARTITION = "debug"
UP_TIMEOUT_S = 60
STOP_TIMEOUT_S = 15


class Failure(Exception):
    """One line for the user; exit 1."""


def slurm_dir(arg: str | None) -> Path:
    return Path(arg or os.environ.get("SLURM_DIR") or ROOT / ".slurm").resolve()


class Layout:
    """Every file of the cluster, under one folder."""

    def __init__(self, base: Path):
        self.base = base
        self.conf = base / "slurm.conf"
        self.munge = base / "munge"
        self.key = self.munge / "munge.key"
        # The socket lives apart from the key: munged wants the key's folder closed to others
        # (0700) and the socket's folder open to all for execute (0755), so clients can reach it.
        self.sockets = base / "munge-socket"
        self.socket = self.sockets / "munge.socket.2"
        self.state = base / "state"
        self.spool = base / "spool"
        self.log = base / "log"
        self.run = base / "run"
        self.jobcomp = base / "jobcomp.txt"
        # name, its /proc/<pid>/comm, its pid file, its log file (start order)
        self.daemons = (
            ("munged", "munged", self.run / "munged.pid", self.log / "munged.log"),
            ("slurmctld", "slurmctld", self.run / "slurmctld.pid", self.log / "slurmctld.log"),
            ("slurmd", "slurmd", self.run / "slurmd.pid", self.log / "slurmd.log"),
        )

    def env(self) -> dict:
        return dict(os.environ, SLURM_CONF=str(self.conf))


def tool(name: str) -> str:
    path = shutil.which(name) or shutil.which(name, path=os.pathsep.join(SBIN))
    if path is None:
        raise Failure(f"no `{name}` on PATH or in /usr/sbin: install SLURM and munge ({INSTALL})")
    return path


def port(var: str, default: int) -> int:
    raw = os.environ.get(var, str(default))
    if not raw.isdigit() or not 1024 <= int(raw) <= 65535:
        raise Failure(f"{var}={raw!r}: expected a port number 1024-65535")
    return int(raw)


def alive(pid_file: Path, comm: str) -> int | None:
    """The pid in ``pid_file`` when that process runs and is ``comm`` (not a reused pid), else None."""
    try:
        pid = int(pid_file.read_text().split()[0])
        name = Path(f"/proc/{pid}/comm").read_text().strip()
    except (OSError, ValueError, IndexError):
        return None
    state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[-1].split()[0]
    return pid if name == comm and state != "Z" else None


def run(cmd: list[str], env: dict, what: str, timeout: float = 30) -> str:
    try:
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise Failure(f"{what}: `{' '.join(cmd)}` did not answer within {timeout:.0f} s") from None
    if r.returncode != 0:
        msg = (r.stderr.strip() or r.stdout.strip()).splitlines()
        raise Failure(f"{what}: `{' '.join(cmd)}` exit {r.returncode}: {msg[-1] if msg else 'no output'}")
    return r.stdout


def node_state(lay: Layout) -> str | None:
    """The node's state as sinfo prints it (idle, mixed, down*, ...), None when slurmctld does not answer."""
    try:
        r = subprocess.run(
            [tool("sinfo"), "-h", "-N", "-n", NODE, "-o", "%T"],
            env=lay.env(),
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return None
    return r.stdout.strip() or None if r.returncode == 0 else None


def hardware() -> dict:
    """CPUs, sockets, cores, threads and memory (MB) of this machine, as slurmd -C reads them."""
    out = run([tool("slurmd"), "-C"], dict(os.environ), "reading this machine's CPUs and memory")
    fields = dict(tok.split("=", 1) for tok in out.split() if "=" in tok)
    keys = ("CPUs", "Boards", "SocketsPerBoard", "CoresPerSocket", "ThreadsPerCore", "RealMemory")
    missing = [k for k in keys if not fields.get(k, "").isdigit()]
    if missing:
        raise Failure(f"`slurmd -C` printed no {', '.join(missing)}: {out.strip()[:200]}")
    return {k: int(fields[k]) for k in keys}


def write_conf(lay: Layout, ctld_port: int, slurmd_port: int) -> dict:
    hw = hardware()
    node = " ".join(f"{k}={v}" for k, v in hw.items())
    conf = f"""\
# Written by tools/slurm_cluster.py up ({time.strftime("%Y-%m-%d %H:%M:%S")}): a single-node cluster.
ClusterName={CLUSTER}
SlurmctldHost={NODE}
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={lay.socket}
MpiDefault=none
SwitchType=switch/none
# No cgroups in a container: plain /proc process tracking, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1024
ReturnToService=2
# No slurmdbd: each finished job's final state goes to JobCompLoc (`sacct --completion` reads it).
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc={lay.jobcomp}
MinJobAge=3600
StateSaveLocation={lay.state}
SlurmdSpoolDir={lay.spool}
SlurmctldPidFile={lay.run / "slurmctld.pid"}
SlurmdPidFile={lay.run / "slurmd.pid"}
SlurmctldLogFile={lay.log / "slurmctld.log"}
SlurmdLogFile={lay.log / "slurmd.log"}
SlurmctldDebug=info
SlurmdDebug=info
NodeName={NODE} NodeAddr=127.0.0.1 {node} State=UNKNOWN
PartitionName={PARTITION} Nodes={NODE} Default=YES MaxTime=INFINITE State=UP
"""
    write_nofollow(lay.conf, conf.encode(), 0o644)
    return hw


def write_nofollow(path: Path, data: bytes, mode: int) -> None:
    """Write ``path`` whole without following a link: a planted symlink (to /etc/..., to a missing
    path) is refused, never written through; the new content replaces the file atomically."""
    import stat

    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        kind = "a symbolic link" if stat.S_ISLNK(st.st_mode) else "not a regular file"
        raise Failure(f"{path} is {kind}: refusing to write through it (remove it, or use another --dir)")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, mode)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        if os.path.lexists(tmp):
            os.unlink(tmp)
        raise


def check_key(lay: Layout) -> bool:
    """Whether a usable key is there: a regular file of at least 32 bytes, owned by this user
    and readable by nobody else (munged's own check, which ``--force`` would disable). A link or a
    key others own or can read is refused (one line): it is no secret, and replacing it is the
    user's decision."""
    import stat

    try:
        st = os.lstat(lay.key)
    except FileNotFoundError:
        return False
    if not stat.S_ISREG(st.st_mode):
        what = "a symbolic link" if stat.S_ISLNK(st.st_mode) else "not a regular file"
        raise Failure(f"{lay.key} is {what}: expected a key file (remove it, and `up` writes a new one)")
    if st.st_uid != os.geteuid() or st.st_mode & 0o077:
        raise Failure(
            f"{lay.key} is owned by uid {st.st_uid} with mode {stat.S_IMODE(st.st_mode):04o}: expected a key "
            f"owned by uid {os.geteuid()} that only it can read (0400); remove it and `up` writes a new one"
        )
    return st.st_size >= 32


def write_key(lay: Layout) -> None:
    if check_key(lay):
        return
    write_nofollow(lay.key, os.urandom(1024), 0o400)


def start(lay: Layout, name: str, comm: str, pid_file: Path, log: Path) -> None:
    if name == "munged":
        cmd = [
            tool("munged"),  # without --force: munged checks the key's and folder's permissions itself
            f"--socket={lay.socket}",
            f"--key-file={lay.key}",
            f"--pid-file={pid_file}",
            f"--log-file={log}",
            f"--seed-file={lay.munge / 'munged.seed'}",
        ]
    elif name == "slurmctld":
        cmd = [tool("slurmctld"), "-f", str(lay.conf)]
    else:
        cmd = [tool("slurmd"), "-f", str(lay.conf), "-N", NODE]
    # The daemons fork into the background by themselves; their own pid file says they are up.
    r = subprocess.run(cmd, env=lay.env(), capture_output=True, text=True, timeout=30, check=False)
    err = (r.stderr.strip() or r.stdout.strip()).splitlines()
    if r.returncode != 0:
        raise Failure(f"{name} did not start (exit {r.returncode}): {err[-1] if err else last_error(log)}")
    deadline = time.monotonic() + 15
    while alive(pid_file, comm) is None:
        if time.monotonic() > deadline:
            raise Failure(
                f"{name} wrote no live pid to {pid_file} within 15 s: {last_error(log)} (log: {log})"
            )
        time.sleep(0.2)


def last_error(log: Path) -> str:
    try:
        lines = [s for s in log.read_text(errors="replace").splitlines() if "error" in s.lower()]
    except OSError:
        return "no log"
    return lines[-1].strip() if lines else "no error in its log"


def check_port(p: int, var: str) -> None:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", p))
        except OSError:
            raise Failure(
                f"port {p} is in use (another slurmctld/slurmd?): set {var} to a free port"
            ) from None


def up(lay: Layout) -> int:
    if os.geteuid() != 0:
        raise Failure(
            f"needs root (slurmd runs each job as its user; munged's key): this is uid {os.geteuid()}"
        )
    for name in ("munged", "slurmctld", "slurmd", "sinfo", "sbatch"):
        tool(name)
    running = {name: alive(pid, comm) for name, comm, pid, _ in lay.daemons}
    if all(running.values()):
        state = node_state(lay)
        print(
            f"slurm: already running in {lay.base} (pids {', '.join(f'{k} {v}' for k, v in running.items())}; "
            f"node {NODE}: {state or 'slurmctld does not answer'})"
        )
        print(f"export SLURM_CONF={lay.conf}")
        return 0 if state else 1
    ctld_port = port("SLURM_CTLD_PORT", 6817)
    slurmd_port = port("SLURM_SLURMD_PORT", 6818)
    for d in (lay.base, lay.munge, lay.sockets, lay.state, lay.spool, lay.log, lay.run):
        if d.is_symlink():
            raise Failure(
                f"{d} is a symbolic link: expected a plain folder (remove it, or use another --dir)"
            )
        d.mkdir(parents=True, exist_ok=True)
    lay.munge.chmod(0o700)
    lay.sockets.chmod(0o755)
    if not any(running.values()):
        if not running["slurmctld"]:
            check_port(ctld_port, "SLURM_CTLD_PORT")
        check_port(slurmd_port, "SLURM_SLURMD_PORT")
        hw = write_conf(lay, ctld_port, slurmd_port)
        write_key(lay)
        print(f"slurm: {lay.conf}: node {NODE} with {hw['CPUs']} CPUs, {hw['RealMemory']} MB")
    elif not lay.conf.is_file() or not lay.key.is_file():
        raise Failure(f"some daemons run but {lay.conf} or {lay.key} is gone: run `make slurm-down` first")
    t0 = time.monotonic()
    for name, comm, pid_file, log in lay.daemons:
        if running[name]:
            print(f"slurm: {name} already running (pid {running[name]})")
            continue
        start(lay, name, comm, pid_file, log)
        print(f"slurm: {name} started (pid {alive(pid_file, comm)})")
    state = None
    while time.monotonic() - t0 < UP_TIMEOUT_S:
        for name, comm, pid_file, log in lay.daemons:
            if alive(pid_file, comm) is None:
                raise Failure(f"{name} exited after starting: {last_error(log)} (log: {log})")
        state = node_state(lay)
        if state == "idle":
            break
        time.sleep(0.5)
    else:
        raise Failure(
            f"node {NODE} is {state or 'unknown to slurmctld'} after {UP_TIMEOUT_S} s, not idle "
            f"(logs: {lay.log}/slurmctld.log, slurmd.log)"
        )
    print(f"slurm: up in {time.monotonic() - t0:.1f} s, node {NODE} idle, partition {PARTITION}")
    print(f"export SLURM_CONF={lay.conf}")
    return 0


def cancel_jobs(lay: Layout) -> None:
    if node_state(lay) is None:
        return
    r = subprocess.run(
        [tool("squeue"), "-h", "-o", "%i"],
        env=lay.env(),
        capture_output=True,
        text=True,
        timeout=10,
        check=False,
    )
    jobs = r.stdout.split() if r.returncode == 0 else []
    if not jobs:
        return
    run([tool("scancel"), *jobs], lay.env(), "cancelling the cluster's jobs")
    deadline = time.monotonic() + STOP_TIMEOUT_S
    while time.monotonic() < deadline:
        r = subprocess.run(
            [tool("squeue"), "-h", "-o", "%i"], env=lay.env(), capture_output=True, text=True, check=False
        )
        if r.returncode != 0 or not r.stdout.split():
            break
        time.sleep(0.5)
    print(f"slurm: cancelled {len(jobs)} job{'' if len(jobs) == 1 else 's'}")


def stop(name: str, comm: str, pid_file: Path) -> bool:
    pid = alive(pid_file, comm)
    if pid is None:
        pid_file.unlink(missing_ok=True)
        return False
    os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_TIMEOUT_S
    while alive(pid_file, comm) == pid and time.monotonic() < deadline:
        time.sleep(0.2)
    if alive(pid_file, comm) == pid:
        os.kill(pid, signal.SIGKILL)
        print(f"slurm: {name} (pid {pid}) ignored SIGTERM for {STOP_TIMEOUT_S} s: killed")
        time.sleep(0.5)
    if alive(pid_file, comm) == pid:
        raise Failure(f"{name} (pid {pid}) is still running after SIGKILL")
    pid_file.unlink(missing_ok=True)
    print(f"slurm: {name} stopped (pid {pid})")
    return True


def down(lay: Layout) -> int:
    if not any(alive(pid, comm) for _, comm, pid, _ in lay.daemons):
        print(f"slurm: not running (no live daemon in {lay.run})")
        return 0
    if alive(lay.daemons[0][2], "munged") and alive(lay.daemons[1][2], "slurmctld"):
        cancel_jobs(lay)
    for name, comm, pid_file, _ in reversed(lay.daemons):
        stop(name, comm, pid_file)
    print("slurm: down")
    return 0


def status(lay: Layout) -> int:
    running = {name: alive(pid, comm) for name, comm, pid, _ in lay.daemons}
    for name, pid in running.items():
        print(f"{name:10s} {'running, pid ' + str(pid) if pid else 'not running'}")
    state = node_state(lay) if running["munged"] and running["slurmctld"] else None
    print(f"{'node':10s} {NODE}: {state or 'no answer'}")
    print(f"SLURM_CONF={lay.conf}")
    return 0 if all(running.values()) and state else 3


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        print(f"slurm_cluster: {message} (usage: up|down|status [--dir DIR])", file=sys.stderr)
        sys.exit(2)


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=__doc__.splitlines()[0])
    p.add_argument("command", choices=("up", "down", "status"))
    p.add_argument("--dir", help="the cluster's folder (default $SLURM_DIR, else .slurm/ in the repository)")
    a = p.parse_args(argv)
    lay = Layout(slurm_dir(a.dir))
    try:
        return {"up": up, "down": down, "status": status}[a.command](lay)
    except Failure as e:
        print(f"slurm {a.command}: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"slurm {a.command}: {e.filename or lay.base}: {e.strerror}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
