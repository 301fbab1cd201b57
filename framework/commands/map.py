"""``reparto map build SCENE``: rasterize a scene into a ROS map_server map."""

from __future__ import annotations

from pathlib import Path

from ..terminal import printable


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("map", help="build occupancy maps from scenes",
                              description="Occupancy maps (ROS map_server PNG + YAML) built from scene geometry.")
    sub = p.add_subparsers(dest="map_command", metavar="ACTION", required=True)
    b = sub.add_parser("build", help="rasterize a scene's static geometry at laser height (0.05 m cells)")
    b.add_argument("scene", help="scene YAML (e.g. scenes/office.yaml) or a scene name")
    b.add_argument("-o", "--output", help="map YAML to write (default: the scene's 'map:' path)")
    b.add_argument("--resolution", type=float, default=0.05, help="cell size in metres (default 0.05)")
    b.set_defaults(func=run)


def run(args) -> int:
    from ..errors import Diagnostic, InputError
    from ..maps import build_map, save_map
    from ..scene import load_scene

    if not 0.005 <= args.resolution <= 1.0:
        raise InputError(Diagnostic("--resolution", 1, 1, f"resolution {args.resolution} m outside [0.005, 1]"))
    scene = load_scene(args.scene)
    m = build_map(scene, args.resolution)
    target = Path(args.output) if args.output else scene.map_path
    png, yml = save_map(m, target)
    rows, cols = m.shape
    print(printable(f"{yml}: {cols}x{rows} cells at {m.resolution_m} m, {int(m.occupied.sum())} occupied ({png.name})"))
    return 0
