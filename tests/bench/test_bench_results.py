"""bench/run_all.py's results file and bench/make_page.py's page: merging a
subset of scripts, the machine and commit recorded, every figure on the
page (also ones nobody declared), goals judged on the median, and the
committed page being exactly what the committed results file gives."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))
import _goals  # noqa: E402
import _stats  # noqa: E402
import make_page  # noqa: E402
import run_all  # noqa: E402


def test_spread_is_median_with_min_max_and_the_fastest():
    out: dict = {}
    assert _stats.figure(out, "rtf", [11.7, 8.7, 8.0], higher_is_better=True) == 8.7
    assert out["rtf_spread"] == {"min": 8.0, "max": 11.7, "n": 3, "fastest": 11.7}
    assert _stats.spread([3.0, 1.0, 2.0, 10.0], higher_is_better=False)["fastest"] == 1.0


def test_goals_are_judged_on_the_median():
    """The issue's example: fastest 11.7 meets rtf >= 10, the median 8.7 does not."""
    results: dict = {"mission": {}}
    _stats.figure(results["mission"], "rtf", [11.7, 8.7, 8.0], higher_is_better=True)
    row = next(r for r in _goals.table(results).splitlines() if "`mission.rtf`" in r)
    assert "8.7 (8-11.7, n=3)" in row and row.endswith("| **no** |")


def _fake_bench(tmp_path, monkeypatch, scripts: dict[str, str]):
    for name, body in scripts.items():
        (tmp_path / f"{name}.py").write_text(body)
    monkeypatch.setattr(run_all, "benchmarks", lambda: {n: tmp_path / f"{n}.py" for n in sorted(scripts)})
    monkeypatch.setattr(run_all, "RESULTS", tmp_path / "results")


def test_a_subset_replaces_its_own_figures_and_keeps_the_others(tmp_path, monkeypatch):
    _fake_bench(
        tmp_path,
        monkeypatch,
        {
            "alpha": 'import json; print(json.dumps({"a.x": 1, "a.old": 5}))',
            "beta": 'import json; print(json.dumps({"b": {"y": 2}}))',
        },
    )
    out = tmp_path / "results" / "2026-12-13.json"
    assert run_all.main(["--out", str(out)]) == 0
    first = json.loads(out.read_text())
    assert first["a"] == {"x": 1, "old": 5} and first["b"] == {"y": 2}
    meta = first["_meta"]
    assert meta["machine"]["cores"] >= 1 and meta["date"] == "2026-12-13"
    assert set(meta["scripts"]) == {"alpha", "beta"}
    assert len(meta["scripts"]["alpha"]["load_avg_start"]) == 3 and meta["scripts"]["alpha"]["commit"]
    (tmp_path / "alpha.py").write_text('import json; print(json.dumps({"a.x": 3}))')
    assert run_all.main(["alpha", "--out", str(out)]) == 0
    second = json.loads(out.read_text())
    assert second["a"] == {"x": 3}  # alpha's old figure is gone, not left stale
    assert second["b"] == {"y": 2} and second["_meta"]["scripts"]["beta"] == meta["scripts"]["beta"]


def test_a_failing_script_is_an_error_and_drops_its_old_figures(tmp_path, monkeypatch):
    _fake_bench(tmp_path, monkeypatch, {"alpha": 'import json; print(json.dumps({"a.x": 1}))'})
    out = tmp_path / "r.json"
    assert run_all.main(["--out", str(out)]) == 0
    (tmp_path / "alpha.py").write_text("raise SystemExit('broken')")
    assert run_all.main(["--out", str(out)]) == 1
    res = json.loads(out.read_text())
    assert "a" not in res and "alpha" in res["errors"]


def test_an_unknown_script_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    _fake_bench(tmp_path, monkeypatch, {"alpha": "print('{}')"})
    assert run_all.main(["nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["run_all.py: error: no benchmark 'nope' (have: alpha)"]


def test_the_page_shows_undeclared_figures_and_says_what_is_missing():
    results = {
        "_meta": {"date": "2026-12-13", "machine": {"cores": 2}, "scripts": {}},
        "viewer": {
            "frames_per_s": 30.0,
            "frames_per_s_spread": {"min": 28.0, "max": 31.0, "n": 5, "fastest": 31.0},
            "speedup_vs_polling": 4.2,
        },
    }
    page, missing = make_page.render(
        "{{viewer.frames_per_s:spread}} / {{mcl.update_hz_1000x60}}\n"
        "{{TABLE:ratios}}\n{{TABLE:figures}}\n{{TABLE:goals}}",
        results,
        "r.json",
    )
    assert page.splitlines()[1] == "30 (28-31, n=5) / not measured"
    assert missing == ["mcl.update_hz_1000x60"]
    assert "| `viewer.speedup_vs_polling` | 4.2 |" in page  # a ratio nobody declared
    assert "| `viewer.frames_per_s` | 30 (28-31, n=5) |" in page  # every figure of the file
    assert "| `mcl.update_hz_1000x60` | not measured | >= 1000 | - |" in page  # goals from _goals.py
    with pytest.raises(ValueError, match="unknown table"):
        make_page.render("{{TABLE:nope}}", results, "r.json")


def test_the_rounds_spec_shows_the_rounds_own_median_not_the_ratio_of_medians():
    results = {
        "log": {
            "overhead_fraction": 0.02,  # median wall over median wall - 1
            "overhead_fraction_spread": {"median": 0.05, "min": -0.1, "max": 0.2, "n": 5, "fastest": -0.1},
            "mb_per_min": 1.6,
        }
    }
    page, _ = make_page.render(
        "{{log.overhead_fraction:spread}} | {{log.overhead_fraction:rounds}} | {{log.mb_per_min:rounds}}",
        results,
        "r.json",
    )
    assert page.splitlines()[-1] == "0.02 (-0.1-0.2, n=5) | 0.05 (-0.1-0.2, n=5) | 1.6"


def test_the_committed_page_is_what_the_committed_results_file_gives():
    files = run_all.dated_files()
    assert files, "no committed bench/results/YYYY-MM-DD.json"
    res = subprocess.run([sys.executable, str(BENCH / "make_page.py"), "--check"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_the_success_table_shows_each_batch_with_its_wilson_interval(tmp_path, capsys):
    """bench/success.py's records (a real summary of rows) become one row
    each; none yet says so; a broken record is one line, exit 2."""
    from reparto.framework.batch.results import summarize

    sys.path.insert(0, str(BENCH))
    import success

    rows = [
        {
            "run_id": f"r{i}",
            "variant": "v",
            "success": i < 18,
            "status": "SUCCESS" if i < 18 else "FAILURE",
            "leaf": "" if i < 18 else "pick",
            "leaf_reason": "" if i < 18 else "grasp_missed",
            "sim_time_s": 60.0 + i,
        }
        for i in range(20)
    ]
    spec = type(
        "Spec",
        (),
        {
            "name": "success_office",
            "missions": [str(BENCH.parent / "missions" / "deliver_parcel.yaml")],
            "scenes": [None],
            "seeds": list(range(20)),
        },
    )()
    rec = success.result_record(
        summarize(rows, "success_office"),
        spec,
        BENCH / "batches" / "success_office.yaml",
        workers=2,
        wall_s=12.5,
        load=[0.1, 0.2, 0.3],
    )
    assert rec["_meta"]["machine"]["cores"] >= 1 and rec["_meta"]["commit"]
    (tmp_path / "office.json").write_text(json.dumps(rec))
    table = make_page.success_table(tmp_path)
    row = table.splitlines()[2]
    assert row.startswith("| `bench/batches/success_office.yaml` | deliver_parcel.yaml in office, seeds 0-19 |")
    assert "| 20 | 18 | 90.0 % | 69.9-97.2 % | pick: grasp_missed (2) |" in row  # Wilson, as scipy gives it
    assert "2 workers, 12.5 s" in row
    assert "not measured" in make_page.success_table(tmp_path / "none")
    page, _ = make_page.render("{{TABLE:success}}", {}, "r.json", tmp_path)
    assert row in page
    (tmp_path / "broken.json").write_text("{}")
    with pytest.raises(make_page.BadSummary, match=r"broken.json:1:1: error: not a success summary"):
        make_page.success_table(tmp_path)
    assert set(success.batch_files()) == {"office", "office_blocked", "office_kidnap"}


def test_median_ci_holds_the_median_narrows_with_samples_and_is_seeded():
    import random

    rng = random.Random(3)
    few = [rng.gauss(0.05, 0.1) for _ in range(12)]
    many = [rng.gauss(0.05, 0.1) for _ in range(400)]
    lo, hi = _stats.median_ci(few, seed=0)
    assert lo < sorted(few)[6] and sorted(few)[5] < hi and lo < hi
    assert _stats.median_ci(few, seed=0) == [lo, hi]  # the same samples and seed: the same interval
    lo_many, hi_many = _stats.median_ci(many, seed=0)
    assert hi_many - lo_many < (hi - lo) / 2  # 33 times the samples: a narrower interval
    assert lo_many < 0.05 < hi_many  # the true median, at this seed
    # a level of 0.5 is narrower than 0.95; one sample or equal ones: that value
    lo50, hi50 = _stats.median_ci(few, level=0.5, seed=0)
    assert lo <= lo50 and hi50 <= hi and hi50 - lo50 < hi - lo
    assert _stats.median_ci([0.2]) == _stats.median_ci([0.2, 0.2]) == [0.2, 0.2]
    with pytest.raises(ValueError):
        _stats.median_ci([])
