"""What a measurement ran on: the CPU, its load, this process's memory, the versions of
the libraries (the bench's figures and a campaign's wall time carry them)."""

from __future__ import annotations

import os
import platform
import resource
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np


def cpu_model() -> str | None:
    """The CPU's model name (/proc/cpuinfo; None where there is none)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:  # not Linux
        return None
    return next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), None)


def rss_mb() -> float:
    """The resident set size of this process now, MB (Linux /proc; else the peak)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:  # not Linux: the peak is what there is
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def package_version(name: str) -> str | None:
    """The installed version of the distribution ``name``, None when it is not installed."""
    try:
        return version(name)
    except PackageNotFoundError:  # not installed: reported as None
        return None


def versions() -> dict:
    """The versions of Drake, NumPy, MuJoCo (None without it) and Python."""
    return dict(
        drake=package_version("drake"),
        numpy=np.__version__,
        mujoco=package_version("mujoco"),
        python=platform.python_version(),
    )


def machine() -> dict:
    """``cpu_count`` and ``cpu_model`` of this machine."""
    return dict(cpu_count=os.cpu_count(), cpu_model=cpu_model())


def measured_on() -> dict:
    """The date, this machine (``machine``), its 1, 5 and 15 min load averages now and the
    library versions: what a wall time needs beside it to mean something."""
    return dict(date=time.strftime("%Y-%m-%d"), **machine(), load_average=list(os.getloadavg()), versions=versions())
