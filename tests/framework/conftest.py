"""Test skills for tree-level tests that must not depend on the built-in ones."""

from __future__ import annotations

import pytest
from reparto.framework.registry import Registry
from reparto.framework.skill import Param, Port, Skill, Status


class Wave(Skill):
    """Wave the arm `times` times, one wave per tick."""

    name = "wave"
    params = {
        "times": Param(int, default=2, min=1, max=10, doc="how often"),
        "where": Param(str, default="home", refers="location", doc="a place"),
    }
    writes = {"waves": Port(int, "waves done so far")}

    def on_start(self):
        self.done = 0

    def on_tick(self):
        self.done += 1
        self.bb_set("waves", self.done)
        return Status.SUCCESS if self.done >= self.p.times else Status.RUNNING


class Explode(Skill):
    """Raise in on_tick (a buggy skill)."""

    name = "explode"

    def on_tick(self):
        raise RuntimeError("boom")


class Fetch(Skill):
    """Stand-in with the interface of a real skill: a marker id and a goal."""

    name = "fetch"
    params = {
        "marker_id": Param(int, doc="marker", min=0, max=49, refers="marker"),
        "goal": Param((str, dict), default="table_A", refers="location", doc="where"),
        "speed": Param(float, default=0.5, min=0.0, max=2.0, unit="m/s", doc="speed"),
    }
    reads = {"route": Port(list, "a route", optional=True)}
    writes = {"carrying": Port(int, "what we carry")}
    failures = {"unreachable": "out of the arm's reach", "grasp_failed": "the fingers closed on nothing"}

    def on_tick(self):
        self.bb_set("carrying", self.p.marker_id)
        return Status.SUCCESS


class Plan(Skill):
    """Write a one-waypoint route to `goal` (stand-in for plan_route)."""

    name = "plan"
    params = {"goal": Param(str, doc="where")}
    writes = {"route": Port(list, "the route")}

    def on_tick(self):
        self.bb_set("route", [self.p.goal])
        return Status.SUCCESS


class Follow(Skill):
    """Append the route it reads to `followed` (stand-in for follow_path)."""

    name = "follow"
    reads = {"route": Port(list, "the route to drive")}
    writes = {"followed": Port(list, "every route driven, in order")}

    def on_tick(self):
        self.bb_set("followed", (self.bb_get("followed") or []) + [self.bb_get("route")])
        return Status.SUCCESS


@pytest.fixture
def registry() -> Registry:
    return Registry({c.name: c for c in (Wave, Explode, Fetch, Plan, Follow)})
