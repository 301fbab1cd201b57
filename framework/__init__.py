"""Reparto's framework. The public Python API, imported on first use (so
``import reparto.framework`` stays cheap for the CLI):

* :func:`run_mission` / :func:`prepare` (:mod:`.launch`): one mission run,
  the path ``reparto run`` takes;
* :func:`run_batch` / :func:`load_batch` (:mod:`.batch`): many runs on Ray,
  the path ``reparto batch`` takes.
"""

_PUBLIC = {
    "run_mission": "launch",
    "prepare": "launch",
    "MissionRun": "launch",
    "Outcome": "runner",
    "run_batch": "batch.engine",
    "load_batch": "batch.spec",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_PUBLIC[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
