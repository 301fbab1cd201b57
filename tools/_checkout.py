"""A checkout named on a tool's command line (tools/ab_*.py, tools/ir_log_cost.py)."""

from __future__ import annotations

import sys
from pathlib import Path


def named_checkout(arg: str, *needs: str) -> Path:
    """``arg`` resolved, when it holds every file of ``needs`` (paths inside
    a Reparto checkout); else one line ``ARG:1:1: error: ...`` and exit 2."""
    path = Path(arg).resolve()
    missing = [n for n in needs if not (path / n).is_file()]
    if missing:
        print(f"{arg}:1:1: error: not a Reparto checkout (no {' or '.join(needs)})", file=sys.stderr)
        sys.exit(2)
    return path
