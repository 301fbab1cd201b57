"""framework/reach.py: the object-graph walk finds every kind of path a
skill could take to an object it must not reach."""

from __future__ import annotations

import functools

from reparto.framework.reach import find_path


class Truth:
    pass


def is_truth(o):
    return isinstance(o, Truth)


class Holder:
    def __init__(self, value):
        self.value = value

    def get(self):
        return 1


class Mangled:
    __slots__ = ("__b",)

    def __init__(self, b):
        self.__b = b


class WithProperty:
    @property
    def truth(self):
        return Truth()


REGISTRY: list = []


def reads_registry():
    return REGISTRY[0]


def closure_over(value):
    return lambda: value


def test_a_clean_object_reaches_nothing():
    assert find_path(Holder([1, 2.0, "x", {"k": (None,)}]), is_truth) is None


def test_follows_attributes_slots_and_name_mangling():
    assert find_path(Holder(Truth()), is_truth) == "root.value"
    assert find_path(Mangled(Truth()), is_truth) == "root._Mangled__b"


def test_follows_closures_bound_self_defaults_and_partials():
    assert find_path(closure_over(Truth()), is_truth).endswith("cell_contents")
    assert find_path(Holder(Truth()).get, is_truth) == "root.__self__.value"
    assert find_path(lambda t=Truth(): t, is_truth)  # noqa: B008 (a default is what is walked) == "root.__defaults__[0]"
    assert find_path(functools.partial(print, Truth()), is_truth) is not None


def test_follows_containers_properties_and_class_attributes():
    assert find_path({"a": [Holder((1, Truth()))]}, is_truth) == "root['a'][0].value[1]"
    assert find_path(WithProperty(), is_truth) == "root.truth"
    leaky = type("Leaky", (), {"secret": Truth()})
    assert find_path(leaky(), is_truth) is not None


def test_follows_module_state_the_code_uses():
    REGISTRY.append(Truth())
    try:
        assert find_path(Holder(reads_registry), is_truth) == "root.value.__globals__['REGISTRY'][0]"
    finally:
        REGISTRY.clear()
