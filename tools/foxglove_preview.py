"""An approximation of what Foxglove's 3D panel shows for a log, drawn with matplotlib.

Not a Foxglove screenshot (Foxglove is not available where the docs were
made): it reads the log's own messages with the project's reader, resolves
every frame through ``/tf`` at one moment and draws what the 3D panel would:
the map in map grey on the floor, the ``/scene`` and ``/robot/model``
entities (cubes; cylinders and spheres drawn as their bounding boxes), the
laser scan and the camera's frame.

    python tools/foxglove_preview.py LOG.mcap --at 40 -o docs/images/foxglove_preview.png
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402
from reparto.framework.log import LogReader  # noqa: E402
from reparto.framework.log import foxglove as fx  # noqa: E402


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def pose_matrix(translation, rotation) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_matrix(rotation)
    T[:3, 3] = (translation.x, translation.y, translation.z)
    return T


def frames_at(log: LogReader, ns: int) -> dict[str, np.ndarray]:
    """T_world_frame of every frame, from the latest /tf of each child at or before ``ns``."""
    parent: dict[str, tuple[str, np.ndarray]] = {}
    for _t, m in log.decoded("/tf", None, ns):
        for tf in m.transforms:
            parent[tf.child_frame_id] = (tf.parent_frame_id, pose_matrix(tf.translation, tf.rotation))
    out = {"world": np.eye(4)}

    def resolve(f, depth=0):
        if f in out:
            return out[f]
        if f not in parent or depth > 32:
            return None
        p, T = parent[f]
        Tp = resolve(p, depth + 1)
        out[f] = None if Tp is None else Tp @ T
        return out[f]

    for f in list(parent):
        resolve(f)
    return {k: v for k, v in out.items() if v is not None}


def box_faces(T: np.ndarray, size) -> list:
    sx, sy, sz = (float(v) / 2 for v in size)
    c = np.array([[u * sx, v * sy, w * sz, 1.0] for u in (-1, 1) for v in (-1, 1) for w in (-1, 1)])
    p = (T @ c.T).T[:, :3]
    idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [[p[i] for i in f] for f in idx]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--at", type=float, default=30.0, help="mission time, s")
    ap.add_argument("-o", "--output", default="foxglove_preview.png")
    args = ap.parse_args(argv)
    ns = fx.time_ns(args.at)
    log = LogReader(args.log)
    frames = frames_at(log, ns)
    fig = plt.figure(figsize=(12, 8), dpi=110)
    ax = fig.add_subplot(projection="3d")
    for _t, g in log.decoded("/map"):
        cells, res, origin = fx.grid_cells(g)
        grey = np.where(cells == fx.MAP_OCCUPIED, 0.0, np.where(cells == fx.MAP_UNKNOWN, 0.8, 1.0))
        step = max(1, int(0.1 / res))
        sub = grey[::step, ::step]
        ys, xs = np.mgrid[0 : sub.shape[0], 0 : sub.shape[1]] * res * step
        ax.plot_surface(
            origin.x + xs,
            origin.y + ys,
            np.zeros_like(xs),
            facecolors=plt.cm.gray(sub),
            rstride=1,
            cstride=1,
            shade=False,
            linewidth=0,
            antialiased=False,
        )
    entities: dict[str, object] = {}
    for topic in ("/scene", "/robot/model"):
        for _t, upd in log.decoded(topic, None, ns):
            for d in upd.deletions:
                entities.pop(d.id, None)
            for e in upd.entities:
                entities[e.id] = e
    faces, colors = [], []
    for e in entities.values():
        T_frame = frames.get(e.frame_id)
        if T_frame is None:
            continue
        for prims in (e.cubes, e.cylinders, e.spheres):
            for c in prims:
                T = T_frame @ pose_matrix(c.pose.position, c.pose.orientation)
                fs = box_faces(T, (c.size.x, c.size.y, c.size.z))
                faces += fs
                colors += [(c.color.r, c.color.g, c.color.b, max(c.color.a, 0.15))] * len(fs)
    ax.add_collection3d(Poly3DCollection(faces, facecolors=colors, edgecolors=(0, 0, 0, 0.15), linewidths=0.2))
    scans = list(log.decoded("/scan", max(0, ns - 200_000_000), ns))
    if scans and "laser_link" in frames:
        s = scans[-1][1]
        a = np.linspace(s.start_angle, s.end_angle, len(s.ranges))
        r = np.asarray(s.ranges)
        ok = np.isfinite(r)
        pts = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r), np.ones_like(r)])[:, ok]
        w = frames["laser_link"] @ pts
        ax.scatter(w[0], w[1], w[2], s=2, c="red")
    if "wrist_camera_optical" in frames:
        o = frames["wrist_camera_optical"][:3, 3]
        z = frames["wrist_camera_optical"][:3, 2]
        ax.quiver(*o, *(0.3 * z), color="blue")
    ax.set_xlim(-0.5, 10.5), ax.set_ylim(-0.5, 8.5), ax.set_zlim(0, 3)
    ax.set_box_aspect((11, 9, 3))
    ax.view_init(elev=50, azim=-60)
    ax.set_axis_off()
    ax.set_title(
        f"Approximation of Foxglove's 3D panel at t = {args.at:g} s, drawn with matplotlib from the log's "
        "/map, /scene, /robot/model, /tf and /scan (not a Foxglove screenshot)",
        fontsize=9,
    )
    fig.savefig(args.output, bbox_inches="tight")
    print(args.output)
    log.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
