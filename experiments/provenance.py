"""Where and with what a result was made: the one place that records and labels provenance.

Every written result (the reproduce cache's entries and artefacts, ``momtsp solve``'s run files)
records :func:`environment` (git commit, Python, package versions, CPU, platform) and, per solve,
:func:`solve_record` (host, CPU, GPU, process); the tables name CPUs by letter (:func:`cpu_letters`).
"""

from __future__ import annotations

import functools
import importlib.metadata as md
import os
import platform
import socket
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "NOT_RECORDED",
    "PACKAGES",
    "ROOT",
    "portable_config",
    "cpu_model",
    "gpu_model",
    "git_commit",
    "environment",
    "solve_record",
    "entry_cpu",
    "cpu_letters",
    "cpu_legend",
]

#: what an entry made before the cache recorded CPUs says
NOT_RECORDED = "not recorded"
#: the packages whose versions every result records
PACKAGES = ("momtsp", "numpy", "torch", "pymoo", "numba", "pettingzoo", "gymnasium", "pyvrp", "ray")


@functools.lru_cache(maxsize=None)
def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else ``platform.processor()``; read once per process."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def gpu_model() -> str:
    """The first CUDA device's name, or ``"none"``: torch's where the process has imported torch (a neural
    solve), else the NVIDIA driver's (``/proc/driver/nvidia/gpus``), so that a solve without torch does not
    import it (seconds of start-up) just to say so."""
    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        try:
            return torch.cuda.get_device_name(0) if torch.cuda.is_available() else "none"
        except Exception:  # noqa: BLE001 - a driver torch cannot use: no GPU to report
            return "none"
    for info in sorted(Path("/proc/driver/nvidia/gpus").glob("*/information")):
        for line in info.read_text(errors="replace").splitlines():
            if line.startswith("Model:"):
                return line.split(":", 1)[1].strip()
    return "none"


#: the project's root (the folder of the checkout, or of the installed packages)
ROOT = Path(__file__).resolve().parent.parent


def portable_config(config: dict) -> dict:
    """``config`` with a checkpoint path inside the project written relative to its root, so that a
    result written from two clones reads the same (the checkpoint counts by its sha256 anyway)."""
    path = config.get("checkpoint")
    if not path or not Path(path).is_absolute() or not Path(path).resolve().is_relative_to(ROOT):
        return config
    return {**config, "checkpoint": str(Path(path).resolve().relative_to(ROOT))}


def git_commit() -> str:
    """The project's checked-out commit, or ``"unknown"`` outside a git checkout."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def environment() -> dict:
    """The writing process's git commit, Python, package versions, CPU and platform."""
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            pass
    return {
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "packages": versions,
        "driver_cpu": cpu_model(),
        "platform": platform.platform(),
    }


def solve_record() -> dict:
    """Where one solve ran: host, CPU, GPU, process id and the process's speed index
    (:func:`experiments.speed.speed_index`)."""
    from experiments.speed import speed_index

    return {
        "host": socket.gethostname(),
        "cpu": cpu_model(),
        "gpu": gpu_model(),
        "pid": os.getpid(),
        "speed": round(speed_index(), 4),
    }


def entry_cpu(info: dict) -> str:
    """The CPU model a solve's ``info`` names (:data:`NOT_RECORDED` for results from before it was recorded)."""
    return str(info.get("cpu", NOT_RECORDED))


def cpu_letters(models: Iterable[str]) -> dict[str, str]:
    """A letter per CPU model, in order of first appearance (:data:`NOT_RECORDED`: ``?``)."""
    return {
        model: ("?" if model == NOT_RECORDED else chr(ord("A") + i)) for i, model in enumerate(dict.fromkeys(models))
    }


def cpu_legend(letter: dict[str, str]) -> str:
    """The line under a table that names its CPU letters."""
    names = "; ".join(
        f"{code} = {'not recorded (imported from a run before the cache recorded the CPU)' if m == NOT_RECORDED else m}"
        for m, code in letter.items()
    )
    return f"CPUs the seconds were measured on: {names}."
