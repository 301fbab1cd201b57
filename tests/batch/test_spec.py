"""The batch file: expansion, keys, and every error at file:line:col."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from reparto.framework.batch.spec import load_batch, resolve_refs
from reparto.framework.errors import InputError

HERE = Path(__file__).parent
REPO = HERE.parents[1]
DELIVER = REPO / "missions" / "deliver_parcel.yaml"


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "b.yaml"
    p.write_text(text, encoding="utf-8")
    return p


def errors(path: Path) -> list[str]:
    with pytest.raises(InputError) as exc:
        load_batch(path)
    return [str(d) for d in exc.value.diagnostics]


def test_runs_are_the_product_of_the_lists_in_a_stable_order(tmp_path):
    p = write(
        tmp_path,
        f"""batch: grid
mission: {DELIVER}
scenes: [office, office_blocked]
seeds: 3..5
set:
  parcel: [7, 12]
world:
  laser_noise_std_m: [0.01, 0.03]
""",
    )
    runs = load_batch(p).runs()
    assert len(runs) == 2 * 3 * 2 * 2
    assert [r.seed for r in runs[:3]] == [3, 4, 5]
    assert {(r.scene, dict(r.overrides)["parcel"], dict(r.world)["laser_noise_std_m"]) for r in runs} == {
        (s, p_, n) for s in ("office", "office_blocked") for p_ in (7, 12) for n in (0.01, 0.03)
    }
    keys = {r.key("0.1.0") for r in runs}
    assert len(keys) == len(runs)  # every run its own key
    assert runs[0].key("0.1.0") != runs[0].key("0.2.0")  # the project version is part of it
    assert runs[0].key("0.1.0") == load_batch(p).runs()[0].key("0.1.0")  # and it is stable
    assert len({r.variant() for r in runs}) == 8  # variants: everything but the seed


def test_run_spec_gives_the_reparto_run_command_that_reproduces_it(tmp_path):
    p = write(tmp_path, f"batch: b\nmission: {DELIVER}\nseeds: [4]\nset: {{parcel: [12]}}\nworld: {{start: [home]}}\n")
    (run,) = load_batch(p).runs()
    assert run.cli_args() == [str(DELIVER), "--seed", "4", "--set", "parcel=12", "--start", "home"]


@pytest.mark.parametrize(
    "body, expected",
    [
        (
            "batch: b\nmision: x.yaml\nseeds: 0..1\n",
            [
                "b.yaml:2:1: error: unknown key 'mision' (did you mean 'mission'?)",
                "b.yaml:1:1: error: needs exactly one of 'mission: FILE'",
            ],
        ),
        ("batch: b\nmission: nowhere.yaml\nseeds: 0..1\n", ["b.yaml:2:10: error: no mission file 'nowhere.yaml'"]),
        ("batch: b\nmission: {m}\nseeds: 5..2\n", ["b.yaml:3:8: error: seeds must be 'A..B' with A <= B"]),
        ("batch: b\nmission: {m}\nseeds: [1, x]\n", ["b.yaml:3:12: error: a seed is an integer >= 0, got 'x'"]),
        (
            "batch: b\nmission: {m}\nseeds: 0..1\nset:\n  parcel: 7\n",
            ["b.yaml:5:11: error: set 'parcel': expected a non-empty list"],
        ),
        (
            "batch: b\nmission: {m}\nseeds: 0..1\nworld:\n  lazer_noise: [0.1]\n",
            ["b.yaml:5:3: error: unknown world option 'lazer_noise'"],
        ),
        (
            "batch: b\nmission: {m}\nseeds: 0..1\nworld:\n  laser_noise_std_m: [fast]\n",
            ["b.yaml:5:3: error: world laser_noise_std_m: a number >= 0, got 'fast'"],
        ),
        ("batch: b\nmission: {m}\nseeds: 0..1\nkeep_logs: some\n", ["b.yaml:4:12: error: keep_logs must be one of"]),
        (
            "batch: b\nmission: {m}\nseeds: 0..1\ntime_limit_s: -3\n",
            ["b.yaml:4:15: error: time_limit_s must be a number > 0"],
        ),
        (
            "batch: b\nmission: {m}\nseeds: 0..1\nexpect:\n  delivered: [{{parcel: 7}}]\n",
            ["b.yaml:5:15: error: expect delivered: each item is {parcel: ID, table: NAME}"],
        ),
    ],
)
def test_batch_file_errors_point_into_the_file(tmp_path, body, expected):
    p = write(tmp_path, body.format(m=DELIVER))
    got = errors(p)
    for want in expected:
        assert any(g.replace(str(p), "b.yaml").startswith(want) for g in got), (want, got)


def test_missions_are_checked_in_every_scene_and_with_every_value(tmp_path):
    p = write(
        tmp_path,
        f"""batch: b
mission: {DELIVER}
seeds: 0..1
scenes: [office, attic]
set:
  parcel: [7, 99]
  colour: [red]
world:
  start: [kitchen]
""",
    )
    got = [g.replace(str(p), "b.yaml") for g in errors(p)]
    assert any(
        g.startswith("b.yaml:7:3: error: set 'colour' is not a blackboard key of deliver_parcel.yaml") for g in got
    ), got
    p = write(
        tmp_path,
        f"batch: b\nmission: {DELIVER}\nseeds: 0..1\nscenes: [office, attic]\nset:\n  parcel: [7, 99]\n"
        "world:\n  start: [kitchen]\n",
    )
    got = [g.replace(str(p), "b.yaml") for g in errors(p)]
    assert any("unknown scene 'attic'" in g for g in got), got
    assert any("99" in g and "deliver_parcel.yaml" in g for g in got), got  # no marker 99 in the office
    assert any(g.startswith("b.yaml:8:3: error: world start: unknown start 'kitchen'") for g in got), got


def test_expect_references_resolve_from_the_run_blackboard():
    expect = {"delivered": [{"parcel": "${parcel}", "table": "${dropoff}"}], "arrived": "${goal}", "arrive_tol_m": 0.1}
    assert resolve_refs(expect, {"parcel": 12, "dropoff": "table_D", "goal": "home"}) == {
        "delivered": [{"parcel": 12, "table": "table_D"}],
        "arrived": "home",
        "arrive_tol_m": 0.1,
    }


def test_cli_bad_batch_file_is_one_line_and_exit_2(tmp_path):
    p = write(tmp_path, "batch: b\nmission: nowhere.yaml\nseeds: 0..1\n")
    res = subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", "batch", str(p), "-o", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip() == f"{p}:2:10: error: no mission file 'nowhere.yaml' (relative to the batch file)"
    assert not (tmp_path / "out").exists()  # nothing started, nothing written


def test_schema_accepts_the_documented_example_and_rejects_a_typo():
    jsonschema = pytest.importorskip("jsonschema")
    res = subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", "schema", "--batch"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    schema = json.loads(res.stdout)
    from reparto.framework.yamlsrc import load_yaml

    example = load_yaml(REPO / "bench" / "batches" / "office_robustness.yaml")
    jsonschema.validate(example, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**example, "seedz": "0..3"}, schema)
