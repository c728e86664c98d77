"""Software versions and the git commit, written beside every run's results,
and the digest of a package's sources that cache keys carry."""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import platform
import shlex
import subprocess
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Iterable, Sequence

#: Distributions whose versions every run records (import name -> distribution).
DISTRIBUTIONS = {
    "numpy": "numpy",
    "scipy": "scipy",
    "opencv": "opencv-contrib-python-headless",
    "mitsuba": "mitsuba",
    "drjit": "drjit",
    "emcee": "emcee",
    "dask": "dask",
    "distributed": "distributed",
    "circlepose": "circlepose",
}


def _distribution_version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def git_commit(path: Path | None = None) -> str | None:
    """The commit of the repository holding ``path`` (default: this package),
    with ``+dirty`` when the working tree has changes; None outside git."""
    where = Path(path) if path else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                               capture_output=True, text=True, timeout=5)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def software_versions() -> dict[str, str | None]:
    """Versions of numpy, scipy, opencv, mitsuba, drjit, emcee, dask, Python,
    the platform and the git commit (None where unavailable). Read from the
    installed distributions' metadata, so nothing heavy is imported."""
    out: dict[str, str | None] = {k: _distribution_version(v) for k, v in DISTRIBUTIONS.items()}
    if out["opencv"] is None:
        out["opencv"] = _distribution_version("opencv-python-headless") or _distribution_version("opencv-python")
    out["python"] = sys.version.split()[0]
    out["platform"] = platform.platform()
    out["git_commit"] = git_commit()
    return out


def source_digest(packages: Iterable[ModuleType]) -> str:
    """SHA-256 (hex, 16 characters) of the ``.py`` sources of ``packages``, their
    subpackages included: each file's path relative to its package folder, then
    its bytes, in sorted order. A cache key holding it is stale once that code changes."""
    h = hashlib.sha256()
    for pkg in packages:
        root = Path(pkg.__file__).parent
        for f in sorted(root.rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else the platform's processor."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """Cores, CPU model, architecture and the 1-minute load average (a timing
    taken on a loaded machine says so)."""
    return {"cores": os.cpu_count(), "cpu_model": cpu_model(), "arch": platform.machine(),
            "load_average_1min": os.getloadavg()[0]}


def run_record(argv: Sequence[str] | None = None) -> dict:
    """What every bench and experiment result records about its run: the
    software versions, the machine, the command line and the UTC date."""
    args = sys.argv if argv is None else argv
    return {"versions": software_versions(), "machine": machine(),
            "command": shlex.join([Path(sys.executable).name, *args]),
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
