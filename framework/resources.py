"""Where the shipped data lives: scenes, maps, missions, the robot, textures.

The repository's ``scenes/``, ``maps/`` and ``missions/`` folders are
installed as the data packages ``reparto.data.scenes``, ``reparto.data.maps``
and ``reparto.data.missions`` (setuptools ``package-dir``), so a wheel
carries them and they are found through :mod:`importlib.resources` wherever
the package is installed, without moving the folders in the repository.

An editable install made before these packages were mapped has no
``reparto.data``; the folders are then next to ``framework/`` in the source
tree, which is where such an install runs from.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parents[1]


def data_dir(kind: str) -> Path:
    """The folder of one kind of shipped data: ``scenes``, ``maps`` or ``missions``.

    A real directory (the simulator and OpenCV need file paths): wheels and
    editable installs keep package data as plain files.
    """
    try:
        return Path(str(importlib.resources.files(f"reparto.data.{kind}")))
    except ModuleNotFoundError:
        return _SOURCE_ROOT / kind


def scenes_dir() -> Path:
    """Shipped scene files (``office.yaml``, ...), the robot and the assets."""
    return data_dir("scenes")


def maps_dir() -> Path:
    """Shipped occupancy maps (``office.yaml`` + ``office.png``)."""
    return data_dir("maps")


def missions_dir() -> Path:
    """Shipped example missions (``deliver_parcel.yaml``, ...)."""
    return data_dir("missions")


def assets_dir() -> Path:
    """Meshes and marker textures of the scenes."""
    return scenes_dir() / "assets"


def is_mission_name(text: str) -> bool:
    """Whether a command-line argument is a bare name, not a path."""
    return bool(text) and "/" not in text and "\\" not in text and not text.endswith((".yaml", ".yml"))


def shipped_missions() -> list[str]:
    """Names of the shipped missions, sorted."""
    return sorted(p.stem for p in missions_dir().glob("*.yaml"))


def shipped_mission(name: str) -> Path | None:
    """The shipped mission called ``name`` (``deliver_parcel``), or None."""
    if not is_mission_name(name):
        return None
    path = missions_dir() / f"{name}.yaml"
    return path if path.is_file() else None
