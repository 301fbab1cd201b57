"""``reparto map build SCENE``: rasterize a scene into a ROS map_server map."""

from __future__ import annotations

import sys
from pathlib import Path

from ..terminal import printable


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "map",
        help="build occupancy maps from scenes",
        description="Occupancy maps (ROS map_server PNG + YAML) built from scene geometry.",
    )
    sub = p.add_subparsers(dest="map_command", metavar="ACTION", required=True)
    b = sub.add_parser(
        "build",
        help="rasterize a scene's static geometry at laser height (0.05 m cells)",
        description="Rasterize the walls and furniture of a scene that reach the laser's "
        "height into a ROS map_server map (PNG + YAML), as localization and "
        "planning read it.",
    )
    b.add_argument("scene", help="scene YAML (e.g. scenes/office.yaml) or a scene name")
    b.add_argument(
        "-o",
        "--output",
        help="map YAML to write, with its PNG beside it (default: the scene's "
        "'map:' if that map is this scene's, else SCENE_NAME.map.yaml beside the scene)",
    )
    b.add_argument("--resolution", type=float, default=0.05, help="cell size in metres (default 0.05)")
    b.set_defaults(func=run)


def run(args) -> int:
    from ..errors import Diagnostic, InputError
    from ..mapfile import save_map
    from ..maps import build_map
    from ..scene import load_scene

    if not 0.005 <= args.resolution <= 1.0:
        raise InputError(Diagnostic("--resolution", 1, 1, f"resolution {args.resolution} m outside [0.005, 1]"))
    scene = load_scene(args.scene)
    target = Path(args.output) if args.output else default_target(scene)
    m = build_map(scene, args.resolution)
    png, yml = save_map(m, target, built_from=scene.name)
    rows, cols = m.shape
    print(printable(f"{yml}: {cols}x{rows} cells at {m.resolution_m} m, {int(m.occupied.sum())} occupied ({png.name})"))
    return 0


def default_target(scene) -> Path:
    """Where a map is written when the user names no file: the scene's
    ``map:`` when that map is this scene's own (built from it, or absent),
    else ``<scene name>.map.yaml`` beside the scene file (a variant that
    inherits its base's map, or a ``map:`` at some other file, never
    overwrites it). InputError when neither is free."""
    from ..errors import Diagnostic, InputError

    if map_is_ours(scene.map_path, scene.name):
        return scene.map_path
    beside = Path(scene.path).with_name(f"{scene.name}.map.yaml")
    if map_is_ours(beside, scene.name):
        print(
            printable(
                f"note: the scene's map {scene.map_path} is not scene '{scene.name}''s own; its map goes "
                f"beside the scene (point the scene's 'map:' at it to use it)"
            ),
            file=sys.stderr,
        )
        return beside
    raise InputError(
        Diagnostic(
            str(beside),
            1,
            1,
            f"not overwriting: neither {scene.map_path} nor this file is a map built from scene '{scene.name}'",
            "name the output with -o PATH",
        )
    )


def map_is_ours(yaml_path: Path, scene_name: str) -> bool:
    """Whether writing the map of ``scene_name`` to ``yaml_path`` (and its
    PNG) overwrites nothing else: both absent, or a map built from this
    scene (``built_from``; a map from before that key counts when it is
    named after the scene)."""
    import yaml

    png = yaml_path.with_suffix(".png")
    if not yaml_path.exists():
        return not png.exists()
    try:
        meta = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    if not isinstance(meta, dict) or "image" not in meta or "resolution" not in meta:
        return False
    return meta.get("built_from", yaml_path.stem if yaml_path.stem == scene_name else None) == scene_name
