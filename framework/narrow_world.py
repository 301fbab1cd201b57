"""The World object a skill receives: the :class:`~.world.World` interface
and nothing else.

A backend implements the interface with whatever it likes; before a skill
sees it, the backend wraps its methods in a :class:`NarrowWorld`, whose
attributes are exactly the interface's methods (:data:`WORLD_METHODS`) held
as plain callables. A method added to the backend's world class, or an
attribute naming the simulator, therefore never reaches a skill. What the
callables themselves reach is the backend's business: the simulated one
(:mod:`.sim.port`) hands over methods of an object that holds only sensor
readings and pending commands, so that no chain of attributes, closures or
bound ``__self__`` leads from a skill to the simulator or to
:class:`~.world.GroundTruth` (``tests/sim/test_world.py`` walks them all).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable

from .world import World


def world_methods() -> tuple[str, ...]:
    """The method names the :class:`~.world.World` protocol declares, in order."""
    return tuple(name for name, value in vars(World).items() if not name.startswith("_") and inspect.isfunction(value))


WORLD_METHODS = world_methods()


class NarrowWorld:
    """A :class:`~.world.World` made of one callable per interface method.

    Frozen: a skill can neither add attributes nor swap a method (that would
    change the world of every other skill of the mission)."""

    __slots__ = WORLD_METHODS

    def __init__(self, **methods: Callable):
        missing = [n for n in WORLD_METHODS if n not in methods]
        extra = sorted(set(methods) - set(WORLD_METHODS))
        if missing or extra:
            raise TypeError(
                f"a World needs exactly {', '.join(WORLD_METHODS)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; not in the interface: {', '.join(extra)}" if extra else "")
            )
        for name in WORLD_METHODS:
            if not callable(methods[name]):
                raise TypeError(f"World.{name} must be callable, got {type(methods[name]).__name__}")
            object.__setattr__(self, name, methods[name])

    def __setattr__(self, name: str, value) -> None:
        raise AttributeError(f"the world is read-only (tried to set {name!r})")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"the world is read-only (tried to delete {name!r})")

    def __repr__(self) -> str:
        return "<World>"


def narrow(impl: object) -> NarrowWorld:
    """The interface methods of ``impl`` as a :class:`NarrowWorld` (bound
    methods: their ``__self__`` is ``impl``, so ``impl`` itself must hold no
    path to the simulator or the truth)."""
    return NarrowWorld(**{name: getattr(impl, name) for name in WORLD_METHODS})
