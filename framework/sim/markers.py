"""ArUco marker textures and the UV-mapped cube the parcels wear them on.

SAPIEN renders textures only from RGB(A) images on UV-mapped meshes, so each
parcel is a unit cube mesh (``scenes/assets/cube_uv.obj``, every face mapped
to the whole texture, unmirrored seen from outside) scaled to the parcel
size, with ``scenes/assets/markers/aruco_4x4_50_idNN.png``: the DICT_4X4_50
marker, black border included, filling ``marker_length / parcel_size`` of
the face, on a white quiet zone. Both are generated deterministically here
and committed; ``python -m reparto.framework.sim.markers`` regenerates them.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..resources import assets_dir

ASSETS = assets_dir()
CUBE_OBJ = ASSETS / "cube_uv.obj"
TEXTURE_PX = 400
DICTIONARY = cv2.aruco.DICT_4X4_50


def marker_texture(marker_id: int, fill: float) -> np.ndarray:
    """RGB texture (TEXTURE_PX square, uint8) of one marker filling ``fill`` of the side."""
    side = int(round(TEXTURE_PX * fill))
    dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
    marker = cv2.aruco.generateImageMarker(dictionary, int(marker_id), side, borderBits=1)
    img = np.full((TEXTURE_PX, TEXTURE_PX), 255, np.uint8)
    o = (TEXTURE_PX - side) // 2
    img[o : o + side, o : o + side] = marker
    return np.repeat(img[:, :, None], 3, axis=2)


DEFAULT_FILL = 0.75
"""marker_length / parcel_size of the committed textures (0.03 m on 0.04 m)."""


def texture_path(marker_id: int, fill: float = DEFAULT_FILL) -> Path:
    """Committed texture for the default fill; other fills get their own file."""
    tag = "" if abs(fill - DEFAULT_FILL) < 1e-9 else f"_fill{int(round(fill * 1000)):03d}"
    return ASSETS / "markers" / f"aruco_4x4_50_id{int(marker_id):02d}{tag}.png"


def cube_obj_text() -> str:
    """A unit cube centred at the origin; each face UV-mapped to [0, 1]^2
    with u right and v up as seen from outside (u x v = outward normal)."""
    faces = [  # (normal, u axis, v axis)
        ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
        ((-1, 0, 0), (0, -1, 0), (0, 0, 1)),
        ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),
        ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        ((0, 0, -1), (1, 0, 0), (0, -1, 0)),
    ]
    lines = ["# unit cube, every face mapped to the full texture (reparto.framework.sim.markers)"]
    vt = [(0, 0), (1, 0), (1, 1), (0, 1)]
    lines += [f"vt {u} {v}" for u, v in vt]
    for face in faces:
        normal, u_axis, v_axis = (np.array(a, float) for a in face)
        for tu, tv in vt:
            p = 0.5 * normal + (tu - 0.5) * u_axis + (tv - 0.5) * v_axis
            lines.append("v " + " ".join(f"{c:g}" for c in p))
        lines.append("vn " + " ".join(f"{c:g}" for c in normal))
    for i in range(6):
        a = 4 * i + 1
        lines.append(f"f {a}/1/{i + 1} {a + 1}/2/{i + 1} {a + 2}/3/{i + 1}")
        lines.append(f"f {a}/1/{i + 1} {a + 2}/3/{i + 1} {a + 3}/4/{i + 1}")
    return "\n".join(lines) + "\n"


def ensure_assets(marker_ids, fill: float) -> None:
    """Write any missing asset (the committed ones are normally all there)."""
    if not CUBE_OBJ.exists():
        CUBE_OBJ.parent.mkdir(parents=True, exist_ok=True)
        CUBE_OBJ.write_text(cube_obj_text())
    for mid in marker_ids:
        p = texture_path(mid, fill)
        if not p.exists():
            p.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(p), marker_texture(mid, fill))


if __name__ == "__main__":
    CUBE_OBJ.parent.mkdir(parents=True, exist_ok=True)
    CUBE_OBJ.write_text(cube_obj_text())
    for mid in range(50):
        texture_path(mid).parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(texture_path(mid)), marker_texture(mid, DEFAULT_FILL))
    print(ASSETS)
