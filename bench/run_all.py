"""``make bench``: run the benchmark scripts in bench/ and merge their JSON
into a dated results file.

Each ``bench/*.py`` (but this one, ``make_page.py`` and ``_*.py``) prints
one JSON object on stdout; keys written ``a.b`` nest as ``{"a": {"b": ...}}``.
The merge goes to ``bench/results/YYYY-MM-DD.json`` (today, UTC; commit it
when it is the one docs/benchmarks.md is made from) and a copy to
``bench/results/latest.json`` (not committed). ::

    python bench/run_all.py                      # every script
    python bench/run_all.py navigation mission   # only these, merged into today's file
    python bench/run_all.py --out bench/results/2026-12-13.json world
    python bench/run_all.py manipulation --args "manipulation=--trials 10"

Running a subset merges into the existing file: the figures of the scripts
that ran replace their old ones, the others stay (on a day with no file
yet, it starts from the newest dated file). ``_meta`` records the
machine (cores, CPU model, memory), and for each script when it ran, its
wall time, the load average when it started and the commit it ran at, so a
file merged from several runs still says where each figure came from. A
script that fails is recorded under ``errors`` (its old figures are
dropped) and the others still run; the exit status is then 1.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
NOT_BENCHMARKS = {"run_all", "make_page", "success"}
"""Scripts here that are not benchmarks: success.py runs the success-rate batches (hours; by hand)."""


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


def leaf_paths(d: dict, prefix: str = "") -> list[str]:
    """Dotted paths of the non-dict values of ``d``."""
    out = []
    for key, value in d.items():
        path = f"{prefix}{key}"
        out.extend(leaf_paths(value, path + ".") if isinstance(value, dict) and value else [path])
    return out


def drop(d: dict, path: str) -> None:
    """Remove the value at dotted ``path`` and the dicts it leaves empty."""
    *parents, leaf = path.split(".")
    chain, node = [], d
    for p in parents:
        if not isinstance(node.get(p), dict):
            return
        chain.append((node, p))
        node = node[p]
    node.pop(leaf, None)
    for parent, key in reversed(chain):
        if parent[key]:
            break
        del parent[key]


def dated_files() -> list[Path]:
    """The committed-style results files, oldest first."""
    return sorted(p for p in RESULTS.glob("[0-9][0-9][0-9][0-9]-[0-9][0-9]-[0-9][0-9].json"))


def benchmarks() -> dict[str, Path]:
    return {p.stem: p for p in sorted(HERE.glob("*.py")) if p.stem not in NOT_BENCHMARKS and not p.stem.startswith("_")}


def machine() -> dict:
    """What the figures were measured on."""
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = None
    try:
        mem_gb = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError, AttributeError):
        pass
    return {
        "cores": os.cpu_count(),
        "cpu_model": model or platform.processor(),
        "memory_gb": mem_gb,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def commit() -> dict:
    def git(*args):
        res = subprocess.run(["git", *args], cwd=HERE.parent, capture_output=True, text=True)
        return res.stdout.strip() if res.returncode == 0 else ""

    return {
        "commit": git("rev-parse", "HEAD") or "unknown",
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
    }


def run_script(path: Path, args: list[str] = ()) -> tuple[dict | None, dict]:
    """(figures or None, meta) of one benchmark script run with ``args``."""
    meta = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "load_avg_start": [round(x, 2) for x in os.getloadavg()],
        **commit(),
    }
    if args:
        meta["args"] = list(args)
    t0 = time.perf_counter()
    print(f"bench: {path.name} {' '.join(args)}...", file=sys.stderr, flush=True)
    res = subprocess.run([sys.executable, str(path), *args], capture_output=True, text=True)
    meta["wall_s"] = round(time.perf_counter() - t0, 1)
    try:
        if res.returncode != 0:
            raise ValueError(f"exit {res.returncode}: {res.stderr.strip().splitlines()[-1:]}")
        figures = nest(json.loads(res.stdout.strip().splitlines()[-1]))
        print(f"bench: {path.name} done in {meta['wall_s']:.0f} s", file=sys.stderr)
        return figures, meta
    except (ValueError, IndexError) as exc:
        meta["error"] = str(exc)
        print(f"bench: {path.name} FAILED: {exc}", file=sys.stderr)
        return None, meta


def fail(message: str) -> int:
    print(f"run_all.py: error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description="Run the benchmarks and merge their figures into a dated results file.")
    ap.add_argument("scripts", nargs="*", help="benchmark names (bench/NAME.py); default: all")
    ap.add_argument("--out", type=Path, help="results file (default: bench/results/<today UTC>.json)")
    ap.add_argument(
        "--args",
        action="append",
        default=[],
        metavar="NAME=ARGS",
        help="arguments for one script, e.g. 'manipulation=--trials 10' (recorded with its figures)",
    )
    args = ap.parse_args(argv)
    script_args: dict[str, list[str]] = {}
    for item in args.args:
        name, sep, rest = item.partition("=")
        if not sep:
            return fail(f"--args {item!r}: expected NAME=ARGS")
        script_args[name] = rest.split()
    unknown = [s for s in script_args if s not in benchmarks()]
    if unknown:
        return fail(f"--args: no benchmark {', '.join(map(repr, unknown))}")
    known = benchmarks()
    unknown = [s for s in args.scripts if s not in known]
    if unknown:
        return fail(f"no benchmark {', '.join(map(repr, unknown))} (have: {', '.join(known)})")
    out = args.out or RESULTS / f"{time.strftime('%Y-%m-%d', time.gmtime())}.json"
    base = out
    if not out.exists() and args.scripts and args.out is None and dated_files():
        base = dated_files()[-1]  # a subset on a new day: the other scripts' figures come from the newest file
        print(
            f"bench: starting from {base.name} (the figures of the scripts not run stay as measured then)",
            file=sys.stderr,
        )
    results: dict = {}
    if base.exists():
        try:
            results = json.loads(base.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            return fail(f"{base}: cannot merge into it: {exc}")
        if not isinstance(results, dict):
            return fail(f"{base}: cannot merge into it: not a JSON object")
    meta = results.setdefault("_meta", {})
    meta.update(
        {"date": out.stem if out.stem[:4].isdigit() else time.strftime("%Y-%m-%d", time.gmtime()), "machine": machine()}
    )
    scripts_meta = meta.setdefault("scripts", {})
    errors = results.pop("errors", {})
    for name in args.scripts or list(known):
        old = scripts_meta.get(name, {}).get("keys", [])
        for path in old:
            drop(results, path)
        figures, info = run_script(known[name], script_args.get(name, []))
        errors.pop(name, None)
        if figures is None:
            errors[name] = info["error"]
        else:
            info["keys"] = leaf_paths(figures)
            merge(results, figures)
        scripts_meta[name] = info
    if errors:
        results["errors"] = errors
    text = json.dumps(results, indent=2, sort_keys=True) + "\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "latest.json").write_text(text)
    print(f"bench: wrote {out}", file=sys.stderr)
    sys.path.insert(0, str(HERE))
    from _goals import table

    print("\n" + table(results), file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
