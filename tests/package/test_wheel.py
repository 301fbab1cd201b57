"""The wheel on its own: built with ``pip wheel --no-deps``, installed in a
fresh venv outside the repository, used from an empty folder.

The dependencies are not downloaded: the fresh venv sees the site-packages
that hold them through a ``.pth`` file, filtered so that no other reparto
installation (an editable one) is visible. What the test proves is that the
wheel carries everything Reparto reads: the scenes, maps, URDF, marker
textures and the shipped missions.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

pytestmark = [pytest.mark.world, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DEPENDENCIES = (
    "sapien",
    "numpy",
    "py_trees",
    "cv2",
    "mcap",
    "mcap_protobuf",
    "foxglove_schemas_protobuf",
    "google.protobuf",
    "yaml",
    "numba",
    "matplotlib",
    "scipy",
    "networkx",
)


def _site_dirs_of_dependencies() -> set[Path]:
    """The site-packages folders the dependencies are imported from."""
    dirs = set()
    for name in DEPENDENCIES:
        spec = importlib.util.find_spec(name)
        origin = Path(spec.origin)  # site/a/b/__init__.py or site/a/b.py (or .so)
        levels = name.count(".") + 1 if origin.name == "__init__.py" else name.count(".")
        dirs.add(origin.parents[levels])
    return dirs


def _dependency_view(site_dirs: set[Path], view: Path) -> None:
    """A folder of symlinks to the dependencies' site-packages, without any
    reparto distribution or editable-install hook."""
    view.mkdir()
    for d in sorted(site_dirs):
        for entry in d.iterdir():
            low = entry.name.lower()
            if low.startswith(("reparto", "__editable__")) or low.endswith(".pth") or (view / entry.name).exists():
                continue
            (view / entry.name).symlink_to(entry)


def _setuptools_is_recent() -> bool:
    try:
        from importlib.metadata import version

        return int(version("setuptools").split(".")[0]) >= 77
    except Exception:  # noqa: BLE001
        return False


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory):
    """(reparto executable, python, empty folder) of a venv holding only the wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    build = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp / "dist"), str(REPO)]
    if _setuptools_is_recent():  # else pip fetches the build backend pyproject.toml asks for
        build.insert(5, "--no-build-isolation")
    res = subprocess.run(build, capture_output=True, text=True, timeout=300, cwd=tmp)
    assert res.returncode == 0, res.stdout + res.stderr
    wheel = next((tmp / "dist").glob("reparto-*.whl"))

    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    view = tmp / "dependencies"
    _dependency_view(_site_dirs_of_dependencies(), view)
    (site / "zz_dependencies.pth").write_text(f"{view}\n")
    res = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr

    empty = tmp / "elsewhere"
    empty.mkdir()
    return env_dir / "bin" / "reparto", python, empty


def _run(cmd: list, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "REPARTO_"))}
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def test_the_installed_package_is_the_wheel_not_the_checkout(installed_wheel):
    _, python, empty = installed_wheel
    res = _run(
        [
            python,
            "-c",
            "import reparto.framework, reparto.data.scenes as s; print(reparto.framework.__file__); print(s.__file__)",
        ],
        empty,
    )
    assert res.returncode == 0, res.stderr
    for line in res.stdout.split():
        assert str(REPO) not in line and "site-packages" in line, res.stdout


def test_the_wheel_marks_both_packages_typed(installed_wheel):
    _, python, empty = installed_wheel
    code = "import importlib.resources as r; print(*(r.files(p).joinpath('py.typed').is_file() for p in ('reparto.framework', 'reparto.skills')))"
    res = _run([python, "-c", code], empty)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["True", "True"]


def test_validate_a_shipped_mission_by_name(installed_wheel):
    reparto, _, empty = installed_wheel
    res = _run([reparto, "validate", "deliver_parcel", "navigate_blocked"], empty)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "deliver_parcel: ok" in res.stdout and "navigate_blocked: ok" in res.stdout


def test_scene_snapshot_of_a_shipped_scene(installed_wheel):
    reparto, _, empty = installed_wheel
    res = _run([reparto, "scene", "snapshot", "office", "-o", "office.png", "--size", "160x120"], empty)
    assert res.returncode == 0, res.stdout + res.stderr
    import cv2

    img = cv2.imread(str(empty / "office.png"))
    assert img.shape == (120, 160, 3) and img.std() > 5  # a picture, not a blank frame


def test_run_delivers_the_parcel(installed_wheel):
    reparto, _, empty = installed_wheel
    res = _run([reparto, "run", "deliver_parcel", "--log", "out/log.mcap", "--no-report", "--json"], empty)
    assert res.returncode == 0, res.stdout + res.stderr
    assert '"status": "SUCCESS"' in res.stdout
    assert (empty / "out" / "log.mcap").stat().st_size > 0


def test_init_makes_a_project_whose_tree_test_passes(installed_wheel):
    reparto, python, empty = installed_wheel
    res = _run([reparto, "init", "proj"], empty)
    assert res.returncode == 0, res.stdout + res.stderr
    res = _run([reparto, "validate", "missions/my_delivery.yaml"], empty / "proj")
    assert res.returncode == 0, res.stdout + res.stderr
    res = _run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider"], empty / "proj")
    assert res.returncode == 0 and "3 passed" in res.stdout, res.stdout + res.stderr
