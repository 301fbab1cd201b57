"""``python -m reparto.framework.doctor``: can this machine render?

SAPIEN needs a Vulkan device. On a machine without a GPU that is Mesa's
lavapipe, and only Mesa >= 24.3 has the extensions SAPIEN uses (on Debian 12:
``mesa-vulkan-drivers`` from bookworm-backports). The check runs in a child
process because a failing Vulkan driver may abort rather than raise.
"""

from __future__ import annotations

import subprocess
import sys

_PROBE = """
import os, sys
import sapien
scene = sapien.Scene()
camera = scene.add_camera("probe", 32, 24, 1.0, 0.01, 10.0)
scene.update_render()
camera.take_picture()
print("ok", flush=True)
os._exit(0)  # lavapipe sometimes crashes while the interpreter tears down; the answer is in
"""


def can_render(timeout_s: float = 180.0) -> tuple[bool, str]:
    """(True, "") when SAPIEN renders a frame here, else (False, why)."""
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return False, "the render probe timed out"
    if res.returncode == 0 and "ok" in res.stdout:
        return True, ""
    tail = (res.stderr.strip().splitlines() or ["unknown error"])[-1]
    return False, tail


def main() -> int:
    ok, why = can_render()
    if ok:
        print("renderer: ok")
        return 0
    print(
        f"renderer: SAPIEN cannot render here ({why}).\n"
        "  On Debian 12 install a newer Mesa from backports: add the bookworm-backports suite of\n"
        "  the Debian archive (or mirror) in your apt sources ('sh tools/apt-backports.sh' in a\n"
        "  Reparto checkout does it), then\n"
        "    apt-get update && apt-get install -y -t bookworm-backports mesa-vulkan-drivers",
        file=sys.stderr,
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
