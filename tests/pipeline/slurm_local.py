"""A real single-node SLURM on localhost for the tests: munged, slurmctld and slurmd in a temp dir.

Debian's ``slurm-wlm`` and ``munge`` are installed with apt-get where they are
missing (as root, with apt-get available). Every daemon gets its own key,
socket, spool, state and log files under the given directory and free TCP
ports, so a second instance (another test session) never collides with this
one. The node is ``localhost`` with ``proctrack/linuxproc``, ``task/none`` and
``select/cons_tres``, and a ``RealMemory`` so that memory requests can be
satisfied (without it every ``sbatch --mem`` is refused).

Client commands (``sbatch``, ``squeue``, ``scancel``), including the ones
dask-jobqueue runs, find this cluster through ``SLURM_CONF``, which
:func:`local_slurm` sets for its duration. On exit, every job is cancelled and
the daemons are stopped by their PIDs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

#: The executables the tests need; missing ones trigger an install of the packages below.
SLURM_COMMANDS = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo")
#: Debian packages that provide them.
SLURM_PACKAGES = ("slurm-wlm", "munge")
#: Memory the node offers to jobs, MiB (kept below the machine's, so slurmd accepts it).
NODE_MEMORY_MIB = 4096
#: Bound on installing the packages, seconds.
INSTALL_TIMEOUT_S = 600
#: Bound on the daemons starting and the node becoming idle, seconds.
START_TIMEOUT_S = 60.0
#: Bound on cancelled jobs leaving the queue at shutdown, seconds.
DRAIN_TIMEOUT_S = 30.0
#: Name of the only partition.
PARTITION = "debug"
#: Size of the munge key in bytes (``mungekey``'s default is 1024).
MUNGE_KEY_BYTES = 1024


class SlurmUnavailable(RuntimeError):
    """SLURM cannot be installed or started here; the message says why."""


@dataclass(frozen=True)
class LocalSlurm:
    """A running single-node cluster: its configuration file, directory and node."""

    conf: Path
    root: Path
    node: str
    partition: str
    memory_mib: int

    def env(self) -> dict[str, str]:
        """``os.environ`` with ``SLURM_CONF`` pointing at this cluster."""
        return {**os.environ, "SLURM_CONF": str(self.conf)}

    def command(self, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
        """Run a SLURM client command against this cluster (text output, not checked)."""
        return subprocess.run(list(args), env=self.env(), capture_output=True, text=True, timeout=timeout)

    def jobs(self, state: str | None = None) -> list[str]:
        """IDs of this cluster's jobs (optionally only those in ``state``, e.g. RUNNING)."""
        args = ["squeue", "--noheader", "--format=%i"] + ([f"--states={state}"] if state else [])
        proc = self.command(*args)
        if proc.returncode != 0:
            raise RuntimeError(f"squeue failed: {proc.stderr.strip()}")
        return proc.stdout.split()

    def logs(self) -> str:
        """The tail of every daemon's log, for assertion messages."""
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-3000:]}"
                         for p in sorted(self.root.glob("*.log")))


def missing_commands() -> list[str]:
    return [c for c in SLURM_COMMANDS if shutil.which(c, path=_sbin_path()) is None]


def _sbin_path() -> str:
    return os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/sbin"])


def ensure_installed() -> None:
    """Install ``slurm-wlm`` and ``munge`` with apt-get where a command is missing, or raise SlurmUnavailable."""
    missing = missing_commands()
    if not missing:
        return
    why = f"SLURM commands missing ({', '.join(missing)})"
    if shutil.which("apt-get") is None:
        raise SlurmUnavailable(f"{why} and no apt-get to install {' '.join(SLURM_PACKAGES)}")
    if os.geteuid() != 0:
        raise SlurmUnavailable(f"{why}; installing {' '.join(SLURM_PACKAGES)} needs root")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for args in (["apt-get", "update"],
                 ["apt-get", "install", "-y", "--no-install-recommends", *SLURM_PACKAGES]):
        proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=INSTALL_TIMEOUT_S)
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            raise SlurmUnavailable(f"{why}; `{' '.join(args)}` failed: {tail[0]}")
    if missing_commands():
        raise SlurmUnavailable(f"still missing after apt-get install: {', '.join(missing_commands())}")


#: Where the kernel takes ports for bind(port 0) and outgoing connections (Linux's default range).
EPHEMERAL_RANGE_FILE = Path("/proc/sys/net/ipv4/ip_local_port_range")
#: Lowest port to try: above the registered services that a test machine may run.
LOWEST_PORT = 10000


#: The ports :func:`_free_port` handed out in this process (free until their daemon binds them).
_HANDED_OUT: set[int] = set()


def _free_port() -> int:
    """A port free now and outside the kernel's ephemeral range.

    A port from bind(port 0) lies in that range, where every outgoing connection
    (dask's, many of them, in this and other processes) also takes its local port,
    so one could take it in the seconds before slurmctld binds it. The search starts
    at a place given by this process's PID, so two test sessions try different ports.
    """
    low, _ = map(int, EPHEMERAL_RANGE_FILE.read_text().split()) if EPHEMERAL_RANGE_FILE.is_file() else (32768, 0)
    span = low - LOWEST_PORT
    for k in range(span):
        port = LOWEST_PORT + (os.getpid() * 7 + k) % span
        if port in _HANDED_OUT:
            continue
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        _HANDED_OUT.add(port)
        return port
    raise SlurmUnavailable(f"no free port in {LOWEST_PORT}..{low - 1}")


def _slurm_conf(root: Path, node: str, munge_socket: Path) -> str:
    cpus = os.cpu_count() or 1
    return "\n".join([
        "ClusterName=rotorpipe-test",
        f"SlurmctldHost={node}(127.0.0.1)",
        f"SlurmctldPort={_free_port()}",
        f"SlurmdPort={_free_port()}",
        "SlurmUser=root",   # the tests run as root; jobs run as the submitting user
        "SlurmdUser=root",
        "AuthType=auth/munge",
        "CredType=cred/munge",
        f"AuthInfo=socket={munge_socket}",
        f"StateSaveLocation={root / 'state'}",
        f"SlurmdSpoolDir={root / 'spool'}",
        f"SlurmctldPidFile={root / 'slurmctld.pid'}",
        f"SlurmdPidFile={root / 'slurmd.pid'}",
        f"SlurmctldLogFile={root / 'slurmctld.log'}",
        f"SlurmdLogFile={root / 'slurmd.log'}",
        "ProctrackType=proctrack/linuxproc",
        "TaskPlugin=task/none",
        "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core_Memory",
        "JobAcctGatherType=jobacct_gather/none",
        "AccountingStorageType=accounting_storage/none",
        "JobCompType=jobcomp/none",
        "MpiDefault=none",
        "SchedulerType=sched/backfill",
        "ReturnToService=2",
        "SlurmdParameters=config_overrides",  # trust the CPUs and memory below, not the probe
        "KillWait=5",
        "MinJobAge=10",
        "InactiveLimit=0",
        f"NodeName={node} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={NODE_MEMORY_MIB} State=UNKNOWN",
        f"PartitionName={PARTITION} Nodes={node} Default=YES MaxTime=INFINITE State=UP",
        "",
    ])


def _spawn(args: list[str], log: Path, env: dict[str, str]) -> subprocess.Popen:
    with open(log, "ab") as f:
        return subprocess.Popen(args, stdout=f, stderr=subprocess.STDOUT, env=env, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    """SIGTERM, then SIGKILL, one daemon this module started (by its PID)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _wait(predicate, what: str, procs: list[subprocess.Popen], cluster: LocalSlurm) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while not predicate():
        dead = [p.args[0] for p in procs if p.poll() is not None]
        if dead:
            raise SlurmUnavailable(f"{', '.join(dead)} exited while waiting for {what}\n{cluster.logs()}")
        if time.monotonic() > deadline:
            raise SlurmUnavailable(f"no {what} within {START_TIMEOUT_S:g} s\n{cluster.logs()}")
        time.sleep(0.3)


def _node_state(cluster: LocalSlurm) -> str:
    proc = cluster.command("sinfo", "--noheader", "--format=%T", f"--nodes={cluster.node}")
    return proc.stdout.strip() if proc.returncode == 0 else ""


def _munge_key(path: Path) -> None:
    path.write_bytes(os.urandom(MUNGE_KEY_BYTES))
    path.chmod(0o400)


@contextlib.contextmanager
def local_slurm(root: Path) -> Iterator[LocalSlurm]:
    """Install where missing, start munged, slurmctld and slurmd under ``root``; yield the cluster.

    Raises :class:`SlurmUnavailable` (with the daemons' logs) if any of them
    cannot be started or the node does not become idle.
    """
    ensure_installed()
    root.mkdir(parents=True, exist_ok=True)
    root.chmod(0o700)  # munged refuses a key or socket directory others can write to
    for d in ("state", "spool", "munge"):
        (root / d).mkdir(mode=0o700, exist_ok=True)
    node = socket.gethostname().split(".")[0]
    munge_dir = root / "munge"
    munge_socket = munge_dir / "munge.socket"
    _munge_key(munge_dir / "munge.key")
    conf = root / "slurm.conf"
    conf.write_text(_slurm_conf(root, node, munge_socket), encoding="ascii")
    cluster = LocalSlurm(conf, root, node, PARTITION, NODE_MEMORY_MIB)
    env = cluster.env()
    which = {c: shutil.which(c, path=_sbin_path()) for c in ("munged", "slurmctld", "slurmd")}
    previous_conf = os.environ.get("SLURM_CONF")
    procs: list[subprocess.Popen] = []
    try:
        procs.append(_spawn([which["munged"], "--foreground", "--force", f"--key-file={munge_dir / 'munge.key'}",
                             f"--socket={munge_socket}", f"--pid-file={munge_dir / 'munged.pid'}",
                             f"--seed-file={munge_dir / 'munged.seed'}", f"--log-file={root / 'munged.log'}"],
                            root / "munged.out.log", env))
        _wait(munge_socket.exists, "munge socket", procs, cluster)
        procs.append(_spawn([which["slurmctld"], "-D", "-c", "-f", str(conf)], root / "slurmctld.out.log", env))
        _wait(lambda: cluster.command("squeue", "--noheader").returncode == 0, "answer from slurmctld", procs, cluster)
        procs.append(_spawn([which["slurmd"], "-D", "-f", str(conf), "-N", node], root / "slurmd.out.log", env))
        _wait(lambda: _node_state(cluster) == "idle", f"idle node {node}", procs, cluster)
        os.environ["SLURM_CONF"] = str(conf)
        yield cluster
    finally:
        if previous_conf is None:
            os.environ.pop("SLURM_CONF", None)
        else:
            os.environ["SLURM_CONF"] = previous_conf
        _shutdown(cluster, procs)


def _shutdown(cluster: LocalSlurm, procs: list[subprocess.Popen]) -> None:
    """Cancel every job and wait for the queue to drain (while slurmd still runs), then stop the daemons."""
    if len(procs) == 3 and all(p.poll() is None for p in procs):
        cluster.command("scancel", f"--partition={cluster.partition}")
        deadline = time.monotonic() + DRAIN_TIMEOUT_S
        while time.monotonic() < deadline:
            with contextlib.suppress(RuntimeError, subprocess.TimeoutExpired):
                if not cluster.jobs():
                    break
            time.sleep(0.3)
    for proc in reversed(procs):
        _stop(proc)
