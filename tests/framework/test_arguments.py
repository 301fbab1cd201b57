"""Command-line numbers and start poses are checked before any start-up
(framework/arguments.py; the start against the scene in launch.resolve_start)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pytest
from reparto.framework import arguments
from reparto.framework.errors import InputError
from reparto.framework.launch import resolve_start
from reparto.framework.mission import parse_mission
from reparto.framework.scene import load_scene
from reparto.framework.world import Pose2D

OFFICE = Path(__file__).parents[2] / "scenes" / "office.yaml"
MISSION = parse_mission("mission: m\nscene: office\ntree: {succeed: {}}\n", "m.yaml")


@pytest.mark.parametrize("text", ["-1", "4294967296", "1.5", "abc", ""])
def test_bad_seeds(text):
    with pytest.raises(argparse.ArgumentTypeError):
        arguments.seed(text)


def test_good_seeds():
    assert arguments.seed("0") == 0 and arguments.seed(str(arguments.MAX_SEED)) == arguments.MAX_SEED


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "0", "-3", "1e9", "x"])
def test_bad_time_limits(text):
    with pytest.raises(argparse.ArgumentTypeError):
        arguments.time_limit(text)


def test_good_time_limit():
    assert arguments.time_limit("12.5") == 12.5


@pytest.mark.parametrize("text", ["1,4,1e308", "nan,0,0", "1,inf,0", "1,2,x", "1,2", "home; rm", ""])
def test_bad_start_texts(text):
    with pytest.raises(argparse.ArgumentTypeError):
        arguments.start(text)


def test_start_texts():
    assert arguments.start("1,4,0.5") == Pose2D(1.0, 4.0, 0.5)
    assert arguments.start("table_A") == "table_A" and arguments.start("random") == "random"


@pytest.mark.parametrize(
    "start, message",
    [
        (Pose2D(50.0, 50.0, 0.0), "is off the floor"),
        (Pose2D(0.05, 4.0, 0.0), "inside wall 3"),
        (Pose2D(5.0, 5.6, 0.0), "inside furniture 'sofa'"),
        (Pose2D(1.2, 1.0, 0.0), "inside table 'table_A'"),
        ("nowhere", "unknown start 'nowhere'"),
    ],
)
def test_start_against_the_scene(start, message):
    scene = load_scene(OFFICE)
    with pytest.raises(InputError) as info:
        resolve_start(start, scene, MISSION, from_argument=True)
    assert str(info.value).startswith("--start:1:1: error: ") and message in str(info.value)


def test_free_starts_pass():
    scene = load_scene(OFFICE)
    for start in ("home", "random", "table_C", Pose2D(5.0, 4.0, math.pi)):
        resolve_start(start, scene, MISSION, from_argument=True)
