"""Checks of the numbers and poses given on the command line.

Pure functions, so the same rules hold for every command and are tested
alone: each is an argparse ``type`` that turns the argument's text into its
value or raises :class:`argparse.ArgumentTypeError` (argparse prints one
line and exits 2, before any start-up). Where the start pose stands in the
scene is checked by :func:`~reparto.framework.launch.resolve_start`.
"""

from __future__ import annotations

import argparse
import math

from .mission import RUN_SETTINGS
from .world import Pose2D

MAX_SEED = 2**32 - 1
"""Seeds are 0 .. 2**32 - 1 (what every random generator of a run accepts)."""
MAX_START_YAW_RAD = 2 * math.pi


def seed(text: str) -> int:
    """``--seed``: an integer in 0 .. :data:`MAX_SEED`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"the seed must be in 0..{MAX_SEED}, got {value}")
    return value


def time_limit(text: str) -> float:
    """``--time-limit``: seconds of mission time, finite and within the
    range of the mission's ``run: time_limit_s``."""
    _, lo, hi = RUN_SETTINGS["time_limit_s"]
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not math.isfinite(value) or not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"the time limit must be {lo:g}..{hi:g} s, got {text}")
    return value


def start(text: str) -> str | Pose2D:
    """``--start``: a location name, ``random``, or ``x,y,yaw`` (metres,
    metres, radians; finite, the yaw within +-2 pi)."""
    if text.count(",") != 2:
        if not text or not text.replace("_", "").isalnum():
            raise argparse.ArgumentTypeError(f"expected a location name, 'random' or x,y,yaw, got {text!r}")
        return text
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,yaw numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise argparse.ArgumentTypeError(f"x,y,yaw must be finite numbers, got {text!r}")
    if abs(yaw) > MAX_START_YAW_RAD:
        raise argparse.ArgumentTypeError(f"the yaw is in radians, within +-{MAX_START_YAW_RAD:.4g}, got {yaw:g}")
    return Pose2D(x, y, yaw)
