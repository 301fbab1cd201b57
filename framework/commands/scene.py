"""``reparto scene snapshot SCENE -o PNG``: a picture of a scene with the robot."""

from __future__ import annotations

import sys
from pathlib import Path

from ..terminal import printable


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "scene",
        help="inspect scenes (render a snapshot)",
        description="Scenes: the simulated site the missions run in.",
    )
    sub = p.add_subparsers(dest="scene_command", metavar="ACTION", required=True)
    s = sub.add_parser(
        "snapshot",
        help="render the scene with the robot to a PNG (headless, CPU is fine)",
        description="Build the scene in the simulator with the robot at a start pose and "
        "render one picture from above or in perspective.",
    )
    s.add_argument("scene", help="scene YAML (e.g. scenes/office.yaml) or a scene name")
    s.add_argument("-o", "--output", required=True, help="PNG file to write")
    s.add_argument("--camera", choices=("top", "perspective"), default="top", help="view (default: top)")
    s.add_argument("--start", default="home", help="robot pose: a location name or 'random' (default: home)")
    s.add_argument("--size", default="1280x960", help="image size WxH in pixels (default 1280x960)")
    s.add_argument("--seed", type=int, default=0, help="seed (for --start random)")
    s.set_defaults(func=run)


def _size(text: str) -> tuple[int, int]:
    from ..errors import Diagnostic, InputError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(Diagnostic("--size", 1, 1, f"expected WxH, got {text!r}")) from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(Diagnostic("--size", 1, 1, f"size {w}x{h} out of range 16..8192"))
    return w, h


def run(args) -> int:
    import cv2

    from ..errors import Diagnostic, InputError
    from ..scene import load_scene

    size = _size(args.size)
    out = Path(args.output)
    if out.suffix.lower() != ".png":
        raise InputError(Diagnostic(str(out), 1, 1, "snapshot output must be a .png file"))
    scene = load_scene(args.scene)
    try:
        from ..sim import make_backend
        from ..sim.snapshot import snapshot

        backend = make_backend(scene, seed=args.seed, start=args.start)
    except RuntimeError as exc:  # no Vulkan device
        print(f"reparto: cannot render: {exc}", file=sys.stderr)
        return 3
    backend.step(0.05)  # let the parcels settle
    rgb = snapshot(backend, args.camera, size)
    backend.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), rgb[:, :, ::-1]):
        raise InputError(Diagnostic(str(out), 1, 1, "cannot write the image"))
    print(printable(f"{out}: {size[0]}x{size[1]} {args.camera} view of {scene.name}"))
    return 0
