"""Map files in ROS map_server format: ``NAME.png`` + ``NAME.yaml``.

:func:`save_map` writes trinary mode (0 occupied, 254 free, 205 unknown; PNG
row 0 is the top, i.e. the largest y); :func:`load_map` reads any such pair
back into a :class:`~reparto.framework.world.OccupancyMap`. How a map is
made from a scene is :mod:`.maps`'s; this module knows no scene, so the
scene format can read its map without an import cycle.

OpenCV (the PNG codec, ~0.3 s to import) is imported where an image is read
or written: validating a mission loads its scene but never its map image.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from .errors import Diagnostic, InputError
from .world import OccupancyMap, Pose2D
from .yamlsrc import load_yaml

FREE, OCCUPIED, UNKNOWN = 254, 0, 205
"""Trinary pixel values."""


def map_image(m: OccupancyMap) -> np.ndarray:
    """The trinary PNG image (row 0 = top = largest y)."""
    img = np.full(m.shape, FREE, np.uint8)
    if m.unknown is not None:
        img[m.unknown] = UNKNOWN
    img[m.occupied] = OCCUPIED
    return np.flipud(img).copy()


def save_map(m: OccupancyMap, yaml_path: str | Path, built_from: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.png`` and ``<stem>.yaml`` (ROS map_server); returns
    both paths. ``built_from`` (a scene's name) is kept in the YAML, so a
    later build knows the file is that scene's map (map_server ignores it)."""
    import cv2

    yaml_path = Path(yaml_path)
    png_path = yaml_path.with_suffix(".png")
    yaml_path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(png_path), map_image(m), [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"cannot write {png_path}")
    meta = {
        "image": png_path.name,
        "mode": "trinary",
        "resolution": float(m.resolution_m),
        "origin": [float(m.origin.x), float(m.origin.y), float(m.origin.yaw)],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    if built_from is not None:
        meta["built_from"] = built_from
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return png_path, yaml_path


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Read a ROS map_server YAML + image into an :class:`OccupancyMap`."""
    import cv2

    yaml_path = Path(yaml_path)
    meta = load_yaml(yaml_path)
    p = str(yaml_path)

    def need(key):
        if not isinstance(meta, dict) or key not in meta:
            raise InputError(Diagnostic(p, 1, 1, f"map YAML is missing '{key}'"))
        return meta[key]

    image = yaml_path.parent / str(need("image"))
    res = need("resolution")
    origin = need("origin")
    if not isinstance(res, (int, float)) or res <= 0:
        raise InputError(Diagnostic(p, meta.loc_of("resolution").line, 1, "resolution must be a positive number"))
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError(Diagnostic(p, meta.loc_of("origin").line, 1, "origin must be [x, y, yaw]"))
    img = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise InputError(Diagnostic(p, meta.loc_of("image").line, 1, f"cannot read map image {image}"))
    occ_t, free_t = float(meta.get("occupied_thresh", 0.65)), float(meta.get("free_thresh", 0.196))
    prob = (255.0 - img.astype(float)) / 255.0
    if int(meta.get("negate", 0)):
        prob = 1.0 - prob
    prob = np.flipud(prob)
    occupied = prob > occ_t
    unknown = ~occupied & ~(prob < free_t)
    return OccupancyMap(
        occupied=occupied.copy(),
        resolution_m=float(res),
        origin=Pose2D(float(origin[0]), float(origin[1]), float(origin[2])),
        unknown=unknown.copy(),
    )
