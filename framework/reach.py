"""What an object can reach: a walk of the object graph, for boundary tests.

:func:`find_path` answers "can a skill holding ``root`` get to a forbidden
object?" by following every reference Python keeps: instance ``__dict__``
and ``__slots__`` (private and name-mangled ones included), closures'
cells, a bound method's ``__self__`` and ``__func__``, default arguments,
containers, classes and their attributes (``gc.get_referents``), plus every
attribute ``dir()`` lists (so properties and attributes of extension
objects, e.g. SAPIEN's ``entity.scene``, are followed too).

Of a function's module globals it follows only the names its code uses
(``co_names``), and it stops at modules: from a module any object can find
the interpreter's whole heap (``gc.get_objects()``, a caller's frame), and
no in-process boundary can stop that. The walk checks what an object
*refers to*, which is what a design can control.
"""

from __future__ import annotations

import gc
import numbers
import sys
import types
from collections import deque
from collections.abc import Callable

import numpy as np

_LEAVES = (str, bytes, bytearray, numbers.Number, type(None), types.CodeType, types.BuiltinFunctionType)


def find_path(
    root: object,
    forbidden: Callable[[object], bool],
    *,
    own_code: tuple[str, ...] = ("reparto",),
    max_objects: int = 200_000,
) -> str | None:
    """The first chain of references from ``root`` to an object for which
    ``forbidden(obj)`` is true, as text (``root.odometry.__self__._b``),
    or None when there is none. Breadth first, so the chain is a shortest one.

    A function's globals that are data are always followed; those that are
    classes or functions only when defined in a module under ``own_code``
    (and the module of ``root``'s class): library code is not what a
    boundary test is about, and following it would walk half the stdlib."""
    own = tuple(own_code) + (type(root).__module__,)
    module_dicts = {id(vars(m)) for m in list(sys.modules.values()) if m is not None and hasattr(m, "__dict__")}
    seen: set[int] = set()
    alive: list[object] = []  # visited objects stay alive, so that no id is reused during the walk
    queue: deque[tuple[object, str]] = deque([(root, "root")])
    while queue:
        obj, path = queue.popleft()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        alive.append(obj)
        if len(seen) > max_objects:
            raise RuntimeError(f"more than {max_objects} objects reachable from {path}: the walk is not bounded")
        if forbidden(obj):
            return path
        if isinstance(obj, _LEAVES) or isinstance(obj, types.ModuleType) or id(obj) in module_dicts:
            continue
        if isinstance(obj, (np.ndarray, np.generic)) and obj.dtype != object:
            continue  # numbers only (their attributes make fresh arrays without end)
        for name, value in _edges(obj, own):
            if id(value) not in seen:
                queue.append((value, f"{path}{name}"))
    return None


def _edges(obj: object, own: tuple[str, ...]):
    """(label, object) for everything ``obj`` refers to."""
    if isinstance(obj, types.FunctionType):
        # of the module's namespace, only the names the code uses (see the module docstring)
        for name in sorted(_global_names(obj.__code__)):
            if name in obj.__globals__:
                value = obj.__globals__[name]
                if isinstance(value, (type, types.FunctionType)) and not _is_own(value, own):
                    continue
                yield f".__globals__[{name!r}]", value
        yield ".__closure__", obj.__closure__
        yield ".__defaults__", obj.__defaults__
        yield ".__kwdefaults__", obj.__kwdefaults__
        yield ".__dict__", obj.__dict__
        return
    if isinstance(obj, dict):
        for k, v in list(obj.items()):
            yield f"[{k!r}]"[:60], v
            yield f".key({k!r})"[:60], k
        return
    if isinstance(obj, (list, tuple, set, frozenset, deque)):
        for i, v in enumerate(list(obj)):
            yield f"[{i}]", v
        return
    if isinstance(obj, types.CellType):
        try:
            yield ".cell_contents", obj.cell_contents
        except ValueError:  # an empty cell
            pass
        return
    if not isinstance(obj, type):  # a class's attributes are in its __dict__, a referent
        for name in _names(obj):
            try:
                value = getattr(obj, name)
            except Exception:  # noqa: BLE001 - a property that fails reaches nothing
                continue
            yield f".{name}", value
    for i, ref in enumerate(gc.get_referents(obj)):
        yield f".<ref {i}: {type(ref).__name__}>", ref


def _is_own(code_object: object, own: tuple[str, ...]) -> bool:
    module = getattr(code_object, "__module__", None) or ""
    return any(module == o or module.startswith(o + ".") for o in own)


def _global_names(code: types.CodeType) -> set[str]:
    """Names a code object (and the functions defined in it) may read as globals."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names


def _names(obj: object) -> list[str]:
    try:
        names = dir(obj)
    except Exception:  # noqa: BLE001
        return []
    dunder_ok = {"__self__", "__func__", "__wrapped__", "__dict__", "__closure__"}
    return [n for n in names if not (n.startswith("__") and n.endswith("__")) or n in dunder_ok]
