"""A throw-away one-node Slurm cluster in a temporary folder, on loopback only: munged,
slurmctld and slurmd with a minimal slurm.conf, for the farm's test and for trying
``make farm`` on one machine. Needs Debian's slurm-wlm and munge (scripts/setup_env.sh
installs them as root) and root, since slurmd starts tasks as their users.

    .venv/bin/python -m renders.farm.cluster -- make farm SCENE=flake FRAMES=1-8

runs the command with SLURM_CONF pointing at a fresh cluster and stops every daemon
afterwards, also when the command fails.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DAEMONS = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "sinfo", "squeue", "scancel")


class ClusterUnavailable(RuntimeError):
    """Why a one-node cluster cannot run here (missing packages, not root, ...)."""


def why_unavailable() -> str | None:
    missing = [name for name in DAEMONS if not shutil.which(name, path=system_path())]
    if missing:
        return (f"Slurm/munge programs missing: {', '.join(missing)} (Debian packages "
                f"slurm-wlm and munge; `make venv` installs them when run as root)")
    if os.geteuid() != 0:
        return "a one-node Slurm cluster needs root (slurmd runs tasks as their users)"
    return None


def system_path() -> str:
    """PATH with the sbin folders, where Debian puts munged, slurmctld and slurmd."""
    return os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/sbin"])


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def slurm_conf(folder: Path, host: str, cpus: int, memory_mb: int) -> str:
    slurmctld_port, slurmd_port = free_port(), free_port()
    return f"""\
ClusterName=cellular-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={slurmctld_port}
SlurmdPort={slurmd_port}
AuthType=auth/munge
AuthInfo=socket={folder}/munge.socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation={folder}/state
SlurmdSpoolDir={folder}/spool
SlurmctldPidFile={folder}/slurmctld.pid
SlurmdPidFile={folder}/slurmd.pid
SlurmctldLogFile={folder}/slurmctld.log
SlurmdLogFile={folder}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MailProg=/bin/true
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={memory_mb} State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
"""


class OneNodeCluster:
    """``with OneNodeCluster() as cluster:`` sets SLURM_CONF in ``cluster.env``; on exit
    every daemon it started is stopped (by its own process id) and the folder removed."""

    def __init__(self, cpus: int | None = None, memory_mb: int = 4000, ready_timeout: float = 30):
        self.cpus = cpus or os.cpu_count() or 1
        self.memory_mb, self.ready_timeout = memory_mb, ready_timeout
        self.processes: list[subprocess.Popen] = []
        self.folder: Path | None = None
        self.env: dict[str, str] = {}

    def __enter__(self) -> "OneNodeCluster":
        reason = why_unavailable()
        if reason:
            raise ClusterUnavailable(reason)
        self.folder = Path(tempfile.mkdtemp(prefix="cellular-slurm-"))
        self.folder.chmod(0o755)  # munged wants its socket's folder searchable by all
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *_):
        self.stop()

    def start(self):
        folder, host = self.folder, socket.gethostname()
        (folder / "state").mkdir()
        (folder / "spool").mkdir()
        key = folder / "munge.key"
        self.check(["mungekey", "--create", f"--keyfile={key}"])
        key.chmod(0o600)
        self.spawn("munged", ["munged", "--foreground", "--force", f"--socket={folder}/munge.socket",
                              f"--key-file={key}", f"--pid-file={folder}/munged.pid",
                              f"--log-file={folder}/munged.log", f"--seed-file={folder}/munged.seed"])
        self.wait_for(lambda: (folder / "munge.socket").exists(), "munged's socket")
        conf = folder / "slurm.conf"
        conf.write_text(slurm_conf(folder, host, self.cpus, self.memory_mb))
        self.env = {**os.environ, "SLURM_CONF": str(conf), "PATH": system_path()}
        self.spawn("slurmctld", ["slurmctld", "-D", "-f", str(conf)])
        self.spawn("slurmd", ["slurmd", "-D", "-f", str(conf), "-N", host])  # whatever the domain
        self.wait_for(self.node_is_idle, "the node to be idle in sinfo")

    def spawn(self, name: str, argv: list[str]):
        log = open(self.folder / f"{name}.out", "w")
        self.processes.append(subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                               env={**os.environ, **self.env,
                                                    "PATH": system_path()}))
        log.close()

    def check(self, argv: list[str]):
        result = subprocess.run(argv, capture_output=True, text=True,
                                env={**os.environ, "PATH": system_path()})
        if result.returncode != 0:
            raise ClusterUnavailable(f"{' '.join(argv)} failed: {result.stderr or result.stdout}")

    def node_is_up(self) -> bool:
        return all(p.poll() is None for p in self.processes)

    def queue_is_empty(self) -> bool:
        result = subprocess.run(["squeue", "-h", "-o", "%A"], capture_output=True, text=True,
                                env=self.env)
        return result.returncode == 0 and not result.stdout.strip()

    def node_is_idle(self) -> bool:
        result = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True,
                                env=self.env)
        return result.returncode == 0 and result.stdout.strip() == "idle"

    def wait_for(self, condition, what: str, raise_on_timeout: bool = True):
        deadline = time.monotonic() + self.ready_timeout
        while time.monotonic() < deadline:
            dead = [p.args[0] for p in self.processes if p.poll() is not None]
            if dead:
                raise ClusterUnavailable(f"{', '.join(dead)} exited while waiting for {what}:\n"
                                         f"{self.logs()}")
            if condition():
                return
            time.sleep(0.2)
        if not raise_on_timeout:
            return
        raise ClusterUnavailable(f"timed out after {self.ready_timeout:.0f} s waiting for "
                                 f"{what}:\n{self.logs()}")

    def logs(self) -> str:
        texts = []
        for path in sorted(self.folder.glob("*.out")) + sorted(self.folder.glob("*.log")):
            texts.append(f"--- {path.name}\n{path.read_text(errors='replace')[-1500:]}")
        return "\n".join(texts)

    def stop(self):
        """Cancel the cluster's jobs (their tasks would outlive slurmd), then SIGTERM
        each daemon (slurmd, slurmctld, then munged), SIGKILL after 10 s."""
        if self.env and self.node_is_up():
            subprocess.run(["scancel", f"--user={os.getuid()}"], capture_output=True,
                           env=self.env, timeout=30)
            self.wait_for(self.queue_is_empty, "cancelled jobs to leave the queue",
                          raise_on_timeout=False)
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                try:
                    process.wait(10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)

    def running(self) -> list[str]:
        return [p.args[0] for p in self.processes if p.poll() is None]


def main(argv: list[str]) -> int:
    command = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    if not command:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        with OneNodeCluster() as cluster:
            print(f"one-node Slurm cluster up: SLURM_CONF={cluster.env['SLURM_CONF']}", flush=True)
            return subprocess.run(command, env=cluster.env).returncode
    except ClusterUnavailable as error:
        print(f"renders.farm.cluster: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
