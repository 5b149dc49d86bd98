"""A throwaway single-node SLURM cluster on this machine, for the launcher test.

Its own slurm.conf, state and logs live in a temporary folder and its daemons listen on their own
ports, so a cluster already configured on the machine is left alone. Needs root (slurmd runs
jobs as their user); Debian's `slurm-wlm` and `munge` are installed when missing.
"""

import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

PACKAGES = ("slurm-wlm", "munge")


class Unavailable(Exception):
    """Why no cluster can be started here (the test skips with it)."""


def install() -> None:
    if shutil.which("sbatch") and shutil.which("slurmd") and shutil.which("munged"):
        return
    if os.geteuid() != 0:
        raise Unavailable(f"SLURM is not installed, and installing {' '.join(PACKAGES)} "
                          "needs root")
    if not shutil.which("apt-get"):
        raise Unavailable("SLURM is not installed and this is not a Debian system")
    env = os.environ | {"DEBIAN_FRONTEND": "noninteractive"}
    for command in (["apt-get", "update", "-qq"],
                    ["apt-get", "install", "-y", "-qq", *PACKAGES]):
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=900)
        if done.returncode != 0:
            raise Unavailable(f"{' '.join(command)} failed: {done.stderr.strip()[-200:]}")


def _memory_mb() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) // 1024
    return 1024


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("", 0))
        return probe.getsockname()[1]


def _run(*command, env=None, check=True):
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=60)
    if check and done.returncode != 0:
        raise Unavailable(f"{' '.join(command)} failed: {(done.stderr or done.stdout).strip()}")
    return done


class Cluster:
    """`env` points SLURM's commands (sbatch, squeue, ...) at this cluster."""

    def __init__(self, folder: Path):
        if os.geteuid() != 0:
            raise Unavailable("starting slurmd needs root")
        install()
        self.folder = folder
        host = socket.gethostname().split(".")[0]
        cpus = os.cpu_count() or 1
        conf = folder / "slurm.conf"
        for sub in ("state", "spool"):
            (folder / sub).mkdir(parents=True, exist_ok=True)
        conf.write_text("\n".join([
            "ClusterName=voxgrasp-test", f"SlurmctldHost={host}",
            f"SlurmctldPort={_free_port()}", f"SlurmdPort={_free_port()}",
            "AuthType=auth/munge", "SlurmUser=root",
            f"StateSaveLocation={folder}/state", f"SlurmdSpoolDir={folder}/spool",
            f"SlurmctldPidFile={folder}/slurmctld.pid", f"SlurmdPidFile={folder}/slurmd.pid",
            f"SlurmctldLogFile={folder}/slurmctld.log", f"SlurmdLogFile={folder}/slurmd.log",
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none", "MpiDefault=none",
            "SelectType=select/cons_tres", "SelectTypeParameters=CR_CPU_Memory",
            "ReturnToService=2", "JobAcctGatherType=jobacct_gather/none",
            "AccountingStorageType=accounting_storage/none",
            f"NodeName={host} CPUs={cpus} RealMemory={_memory_mb() - 512} State=UNKNOWN",
            f"PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP", ""]))
        self.env = os.environ | {"SLURM_CONF": str(conf)}
        if _run("pgrep", "-x", "munged", check=False).returncode != 0:
            _run("/etc/init.d/munge", "start")
        _run("slurmctld", "-f", str(conf), env=self.env)
        _run("slurmd", "-f", str(conf), env=self.env)
        deadline = time.monotonic() + 60
        while _run("sinfo", "-h", "-o", "%T", env=self.env, check=False).stdout.strip() != "idle":
            if time.monotonic() > deadline:
                self.stop()
                raise Unavailable(f"the node did not come up: see {folder}/slurmd.log")
            time.sleep(1)

    def stop(self) -> None:
        _run("scontrol", "shutdown", env=self.env, check=False)
