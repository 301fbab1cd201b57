"""Counting a checkout's instructions under valgrind's cachegrind (tools/ir_*.py).

Each side of an A/B runs its own checkout as the package ``reparto`` (a
symlink in a folder of its own on ``PYTHONPATH``), with a fixed hash seed and
one BLAS thread, so that a count repeats to the instruction.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path


def have_valgrind() -> bool:
    """Whether valgrind is installed; if not, one line ``valgrind:1:1: error: ...`` (the caller exits 2)."""
    if shutil.which("valgrind") is None:
        print("valgrind:1:1: error: valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return False
    return True


def package_dir(tmp: str | Path, side: str, checkout: Path) -> Path:
    """A folder under ``tmp`` where ``reparto`` is ``checkout`` (put it on PYTHONPATH: :func:`env`)."""
    pkg = Path(tmp) / side
    pkg.mkdir()
    (pkg / "reparto").symlink_to(checkout, target_is_directory=True)
    return pkg


def env(pkg_dir: Path) -> dict:
    """The environment of a counted run: ``pkg_dir``'s ``reparto``, a fixed hash seed, one BLAS thread."""
    return dict(os.environ, PYTHONPATH=str(pkg_dir), PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")


def cachegrind(checkout: Path, pkg_dir: Path, code: str, *args: str, out_file: str | Path = "/dev/null"):
    """``python -c code args`` in ``checkout`` under cachegrind (no cache
    simulation; its per-function counts in ``out_file``): the finished process,
    its summary (``I refs``) on stderr."""
    return subprocess.run(
        ["valgrind", "--tool=cachegrind", "--cache-sim=no", f"--cachegrind-out-file={out_file}"]
        + [sys.executable, "-c", code, *args],
        cwd=checkout,
        env=env(pkg_dir),
        capture_output=True,
        text=True,
    )
