"""World options are typed like skill parameters and checked the same way
by validate/run (the bad-mission corpus), make_backend and the JSON Schema."""

from __future__ import annotations

import pytest
from reparto.framework.errors import InputError
from reparto.framework.schema import mission_schema
from reparto.framework.skill import POSE_FIELDS, Param

options = pytest.importorskip("reparto.framework.sim.options")

BAD_WORLDS = [
    {"physics_hz": 0},
    {"physics_hz": "fast"},
    {"gains": {"base_dampin": 1.0}},
    {"gains": {"arm_stiffness": -5}},
    {"camera_size": [0, 0]},
    {"camera_size": [320, 240, 3]},
    {"laser_noise_std_m": -1},
    {"laser_beams": 1.5},
    {"start": {"x": 1.0}},
    {"start": {"x": 1.0, "y": 2.0, "z": 0.0}},
    {"lasr_beams": 10},
]


@pytest.mark.parametrize("world", [w for w in BAD_WORLDS if "start" not in w], ids=lambda w: next(iter(w)))
def test_make_backend_refuses_what_validate_refuses(world):
    from reparto.framework.sim import make_backend

    with pytest.raises(InputError):  # before any simulator is built
        make_backend("office", seed=0, **world)


@pytest.mark.parametrize("world", BAD_WORLDS, ids=lambda w: next(iter(w)))
def test_schema_refuses_what_validate_refuses(world):
    jsonschema = pytest.importorskip("jsonschema")
    from reparto.framework.registry import Registry

    validator = jsonschema.Draft202012Validator(mission_schema(Registry({})))
    assert list(validator.iter_errors({"mission": "m", "tree": {"succeed": {}}, "world": world}))


def test_schema_accepts_good_worlds():
    jsonschema = pytest.importorskip("jsonschema")
    from reparto.framework.registry import Registry

    validator = jsonschema.Draft202012Validator(mission_schema(Registry({})))
    good = {
        "physics_hz": 400,
        "camera_size": [320, 240],
        "gains": {"arm_stiffness": 300.0},
        "start": {"x": 1.0, "y": 4.0, "yaw": 0.5},
        "laser_noise_std_m": 0.0,
    }
    assert not list(validator.iter_errors({"mission": "m", "tree": {"succeed": {}}, "world": good}))
    assert not list(validator.iter_errors({"mission": "m", "tree": {"succeed": {}}, "world": {"start": "home"}}))


def test_every_option_has_a_valid_default():
    for name, param in options.WORLD_OPTIONS.items():
        assert param.check(param.default) is None, name


@pytest.mark.parametrize(
    "physics_hz, tick_hz, n",
    [(200, 20, 10), (200, 200, 1), (200, 30, None), (200, 1000, None), (240, 30, 8), (200, 20.000000000000004, 10)],
)
def test_substeps_per_tick(physics_hz, tick_hz, n):
    assert options.substeps_per_tick(physics_hz, tick_hz) == n


def test_list_and_mapping_params():
    q = Param(list, items=Param(float, min=-3.0, max=3.0), length=3)
    assert q.check([0, 1.5, -2]) is None
    assert q.check([0, 1]) == "expected a list of 3 values, got 2"
    assert q.check([0, "a", 1]).startswith("item 1: expected number")
    assert q.check([0, 9, 1]) == "item 1: must be <= 3.0, got 9"
    pose = Param((str, dict), fields=POSE_FIELDS)
    assert pose.check("home") is None and pose.check({"x": 1, "y": 2}) is None
    assert pose.check({"x": 1}).startswith("missing field 'y'")
    assert pose.check({"x": 1, "y": float("nan")}) == "field 'y': must be finite, got nan"
    assert pose.coerce({"x": 1, "y": 2}) == {"x": 1.0, "y": 2.0}
