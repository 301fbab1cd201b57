"""``reparto init DIR``: a project of your own, the way users start one.

It writes a mission on a scene variant of the shipped office (one more
cabinet, with the map rebuilt for it), a tree test that runs the mission's
logic with scripted skills (``run_tree``, no simulator), the JSON Schemas
the files' editor modelines point at, and a README of three lines. What it
writes validates and its test passes; it never writes into a folder that
already holds files.
"""

from __future__ import annotations

import json
from pathlib import Path

SCENE = "my_office"
MISSION = "my_delivery"
CABINET = {"name": "filing_cabinet", "center": [9.6, 6.0], "size": [0.5, 0.4, 0.9]}
"""What the scene variant adds: a cabinet by room B's east wall, in the map."""

README = f"""\
# {{name}}
Reparto missions: `reparto validate missions/*.yaml` checks them, `pytest` runs their tree test, `reparto run missions/{MISSION}.yaml` runs one in the simulator.
After changing the walls or furniture of scenes/{SCENE}.yaml, rebuild its map: `reparto map build scenes/{SCENE}.yaml`.
"""

TEMPLATES = "init_template"
"""The mission and its tree test, as files beside this module: they are a
mission's data (they name the shipped skills), not the framework's code."""


def template(name: str) -> str:
    """A file of :data:`TEMPLATES` with the project's mission and scene names in."""
    from importlib.resources import files

    text = (files(__package__) / TEMPLATES / name).read_text(encoding="utf-8")
    return text.replace("@MISSION@", MISSION).replace("@SCENE@", SCENE)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "init",
        help="scaffold a project: a mission, a scene variant with its map, a tree test",
        description="Create DIR with a mission (missions/), a variant of the office scene "
        "(scenes/) with its occupancy map (maps/), a tree test (tests/, run with "
        "pytest), the JSON Schemas for editors (schemas/) and a README. DIR must "
        "not exist or be empty.",
    )
    p.add_argument("dir", metavar="DIR", help="the project folder to create")
    p.set_defaults(func=run)


def scene_text() -> str:
    """The variant: the office's furniture plus the cabinet (a scene's
    sections replace its base's, so the list is the office's, extended)."""
    import yaml

    from ..resources import scenes_dir

    office = yaml.safe_load((scenes_dir() / "office.yaml").read_text(encoding="utf-8"))
    items = [*office["furniture"], CABINET]
    furniture = "\n".join("  - " + json.dumps(item).replace('"', "") for item in items)
    return (
        f"# yaml-language-server: $schema=../schemas/scene.schema.json\n"
        f"scene: {SCENE}\n"
        f"description: The shipped office with a filing cabinet in room B, which the map knows.\n"
        f"extends: office\n"
        f"map: ../maps/{SCENE}.yaml\n"
        f"furniture:\n{furniture}\n"
    )


def run(args) -> int:
    from ..errors import Diagnostic, InputError
    from ..mapfile import save_map
    from ..maps import build_map
    from ..registry import installed
    from ..scene import load_scene
    from ..schema import mission_schema, scene_schema

    root = Path(args.dir)
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        raise InputError(Diagnostic(str(root), 1, 1, "exists and is not an empty folder; nothing written"))
    files = {
        "README.md": README.format(name=root.resolve().name),
        f"missions/{MISSION}.yaml": template("mission.yaml"),
        f"scenes/{SCENE}.yaml": scene_text(),
        f"tests/test_{MISSION}.py": template("tree_test.py.txt"),
        "schemas/mission.schema.json": json.dumps(mission_schema(installed()), indent=2) + "\n",
        "schemas/scene.schema.json": json.dumps(scene_schema(), indent=2) + "\n",
    }
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    scene = load_scene(root / "scenes" / f"{SCENE}.yaml")
    save_map(build_map(scene), scene.map_path, built_from=scene.name)
    print(f"{root}: a Reparto project ({', '.join(sorted({rel.split('/')[0] for rel in files} | {'maps'}))})")
    print(f"  cd {root} && reparto validate missions/*.yaml && pytest -q")
    return 0
