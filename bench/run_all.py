"""``make bench``: run every benchmark script in bench/ and merge their JSON.

Each ``bench/*.py`` (but this one) prints one JSON object on stdout. Keys
written ``a.b`` nest as ``{"a": {"b": ...}}``. The merge goes to
``bench/results/latest.json`` with the wall time of each script; a script
that fails is recorded under ``errors`` and the others still run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def nest(flat: dict) -> dict:
    """``{"a.b": 1, "c": {"d.e": 2}}`` -> ``{"a": {"b": 1}, "c": {"d": {"e": 2}}}``."""
    out: dict = {}
    for key, value in flat.items():
        if isinstance(value, dict):
            value = nest(value)
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        if isinstance(value, dict) and isinstance(node.get(leaf), dict):
            merge(node[leaf], value)
        else:
            node[leaf] = value
    return out


def merge(into: dict, other: dict) -> dict:
    for key, value in other.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge(into[key], value)
        else:
            into[key] = value
    return into


def main(argv: list[str]) -> int:
    only = set(argv)
    scripts = sorted(p for p in HERE.glob("*.py") if p.name != "run_all.py" and not p.name.startswith("_"))
    results: dict = {"_meta": {"scripts": {}, "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}}
    errors = {}
    for script in scripts:
        if only and script.stem not in only:
            continue
        t0 = time.perf_counter()
        print(f"bench: {script.name} ...", file=sys.stderr, flush=True)
        res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        results["_meta"]["scripts"][script.stem] = round(wall, 1)
        try:
            if res.returncode != 0:
                raise ValueError(f"exit {res.returncode}: {res.stderr.strip().splitlines()[-1:] }")
            merge(results, nest(json.loads(res.stdout.strip().splitlines()[-1])))
            print(f"bench: {script.name} done in {wall:.0f} s", file=sys.stderr)
        except (ValueError, IndexError) as exc:
            errors[script.stem] = str(exc)
            print(f"bench: {script.name} FAILED: {exc}", file=sys.stderr)
    if errors:
        results["errors"] = errors
    out = HERE / "results" / "latest.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(json.dumps(results, indent=2, sort_keys=True))
    sys.path.insert(0, str(HERE))
    from _goals import table

    print("\n" + table(results), file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
