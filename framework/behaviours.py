"""The framework's own leaves and decorators, bound to mission time.

py_trees' ``Timeout`` measures wall-clock time; a mission runs on simulated
time (possibly many times faster than real time), so ``timeout`` and
``wait`` here read the runner's clock instead. ``check`` and ``set`` resolve
``${...}`` references when they start, like skills do.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.common import Access, Status

from .skill import find_references, resolve_references

Clock = Callable[[], float]

_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "in": lambda current, values: isinstance(values, (list, tuple)) and current in values,
}


class _BlackboardLeaf(py_trees.behaviour.Behaviour):
    """A leaf with a blackboard client for its key and its references."""

    def __init__(self, name: str, key: str, value: Any, access: Access):
        super().__init__(name=name)
        self.key, self.raw_value = key, value
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=key, access=access)
        for ref in find_references(value) - {key}:
            self.bb.register_key(key=ref, access=Access.READ)

    def resolved_value(self) -> Any:
        return resolve_references(self.raw_value, self.bb.get)


class Check(_BlackboardLeaf):
    """SUCCESS if ``blackboard[key] <op> value`` holds, else FAILURE."""

    def __init__(self, name: str, key: str, op: str = "==", value: Any = True):
        super().__init__(name, key, value, Access.READ)
        self.op = op

    def update(self) -> Status:
        exists = self.bb.exists(self.key)
        if self.op in ("exists", "missing"):
            ok = exists == (self.op == "exists")
            self.feedback_message = f"'{self.key}' {'exists' if exists else 'is missing'}"
            return Status.SUCCESS if ok else Status.FAILURE
        if not exists:
            self.feedback_message = f"'{self.key}' is not on the blackboard"
            return Status.FAILURE
        current, expected = self.bb.get(self.key), self.resolved_value()
        try:
            ok = bool(_OPS[self.op](current, expected))
        except TypeError:
            ok = False
        self.feedback_message = f"{self.key}={current!r} {self.op} {expected!r}: {ok}"
        return Status.SUCCESS if ok else Status.FAILURE


class SetValue(_BlackboardLeaf):
    """Write ``value`` to ``blackboard[key]``; SUCCESS."""

    def __init__(self, name: str, key: str, value: Any):
        super().__init__(name, key, value, Access.WRITE)

    def update(self) -> Status:
        self.bb.set(self.key, self.resolved_value(), overwrite=True)
        return Status.SUCCESS


class MissionClock:
    """Mission time, ``tick * dt_s`` seconds: the clock ``wait`` and
    ``timeout`` read. The runner advances ``tick``. It holds two numbers and
    no reference to the runner, so a node holding it (and a skill that walks
    the tree up to that node) reaches neither the runner nor its backend."""

    __slots__ = ("tick", "dt_s")

    def __init__(self, dt_s: float, tick: int = 0):
        self.tick, self.dt_s = tick, dt_s

    def __call__(self) -> float:
        return self.tick * self.dt_s


class Wait(py_trees.behaviour.Behaviour):
    """RUNNING until ``seconds`` of mission time have passed."""

    def __init__(self, name: str, seconds: float, clock: Clock):
        super().__init__(name=name)
        self.seconds, self.clock, self.until = seconds, clock, 0.0

    def initialise(self) -> None:
        self.until = self.clock() + self.seconds

    def update(self) -> Status:
        left = self.until - self.clock()
        self.feedback_message = f"{max(left, 0.0):.2f} s left"
        return Status.SUCCESS if left <= 1e-9 else Status.RUNNING


class Timeout(py_trees.decorators.Decorator):
    """FAILURE (and stop the child) after ``seconds`` of mission time."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, seconds: float, clock: Clock):
        super().__init__(name=name, child=child)
        self.seconds, self.clock, self.deadline = seconds, clock, 0.0

    def initialise(self) -> None:
        self.deadline = self.clock() + self.seconds
        self.feedback_message = ""

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self.clock() >= self.deadline - 1e-9:
            self.feedback_message = f"timeout: child ran longer than {self.seconds:g} s"
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        return self.decorated.status


class Subtree(py_trees.decorators.Decorator):
    """Marks where a subtree was inlined; passes its child's status through."""

    def update(self) -> Status:
        self.feedback_message = self.decorated.feedback_message
        return self.decorated.status
