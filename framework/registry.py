"""Skill discovery: Python entry points in the group ``reparto.skills``.

The built-in skills register exactly the way a third-party package does, one
line each in ``pyproject.toml``::

    [project.entry-points."reparto.skills"]
    pick = "reparto.skills.pick:Pick"

A :class:`Registry` can also take classes directly (tests, notebooks).
"""

from __future__ import annotations

from functools import lru_cache
from importlib.metadata import entry_points

from .nodes import ALIASES, CONTROL_NODES, SUBTREE_FIELDS
from .skill import Skill

GROUP = "reparto.skills"
RESERVED = set(CONTROL_NODES) | set(ALIASES) | SUBTREE_FIELDS


class SkillDefinitionError(Exception):
    """A skill class that breaks the plugin contract."""


def check_skill_class(cls) -> None:
    """Raise :class:`SkillDefinitionError` if ``cls`` is not a usable skill."""
    if not (isinstance(cls, type) and issubclass(cls, Skill)):
        raise SkillDefinitionError(f"{cls!r} is not a subclass of reparto.framework.skill.Skill")
    if not cls.name or not cls.name.isidentifier():
        raise SkillDefinitionError(f"{cls.__name__}.name must be an identifier, got {cls.name!r}")
    if cls.name in RESERVED:
        raise SkillDefinitionError(f"skill name '{cls.name}' is a reserved node type")
    if "name" in cls.params:
        raise SkillDefinitionError(f"{cls.__name__}: 'name' is reserved for the node's display name")


class Registry:
    """Skill classes by registered name."""

    def __init__(self, skills: dict[str, type[Skill]] | None = None):
        self.skills: dict[str, type[Skill]] = {}
        self.broken: dict[str, str] = {}
        """Entry points that failed to load: name -> error (shown by ``reparto skills``)."""
        for cls in (skills or {}).values():
            self.register(cls)

    def register(self, cls: type[Skill]) -> type[Skill]:
        """Add a skill class (usable as a decorator)."""
        check_skill_class(cls)
        self.skills[cls.name] = cls
        return cls

    def get(self, name: str) -> type[Skill] | None:
        return self.skills.get(name)

    def __getitem__(self, name: str) -> type[Skill]:
        """The skill class named ``name`` (KeyError when none is)."""
        return self.skills[name]

    def __contains__(self, name: str) -> bool:
        return name in self.skills

    def names(self) -> list[str]:
        return sorted(self.skills)

    def copy(self) -> Registry:
        other = Registry(dict(self.skills))
        other.broken = dict(self.broken)
        return other

    @classmethod
    def discover(cls) -> Registry:
        """Every installed skill (entry point group ``reparto.skills``)."""
        reg = cls()
        for ep in entry_points(group=GROUP):
            try:
                skill_cls = ep.load()
                check_skill_class(skill_cls)
                if skill_cls.name != ep.name:
                    raise SkillDefinitionError(f"entry point '{ep.name}' loads a skill named '{skill_cls.name}'")
                reg.register(skill_cls)
            except Exception as exc:  # noqa: BLE001 - one broken plugin must not hide the others
                reg.broken[ep.name] = f"{type(exc).__name__}: {exc}"
        return reg


@lru_cache(maxsize=1)
def installed() -> Registry:
    """The discovered registry, cached for the process."""
    return Registry.discover()
