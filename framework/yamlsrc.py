"""Safe YAML loading that remembers where every value came from.

Missions and scenes are YAML written by people, so every error must point at
a line and column. :func:`load_yaml` composes the document with PyYAML's safe
composer and converts the node graph itself, which lets it

* keep each mapping's and sequence's position (:class:`YMap`, :class:`YList`),
* reject duplicate keys (PyYAML silently keeps the last),
* reject every explicit tag outside the YAML core schema (``!!python/...``
  is reported, never constructed),
* bound alias expansion (a "billion laughs" document is an error, not an
  out-of-memory), and reject recursive aliases.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .errors import Diagnostic, InputError

MAX_NODES = 200_000
"""Most YAML nodes one document may expand to (aliases counted each time)."""

_CORE = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_CORE + t for t in ("str", "int", "float", "bool", "null")}


@dataclass(frozen=True)
class Loc:
    """A 1-based source position."""

    line: int
    col: int


class YMap(dict):
    """A dict that knows its own position and those of its keys and values."""

    loc: Loc
    key_locs: dict
    value_locs: dict

    def loc_of(self, key) -> Loc:
        return self.value_locs.get(key, self.loc)

    def key_loc(self, key) -> Loc:
        return self.key_locs.get(key, self.loc)


class YList(list):
    """A list that knows its own position and those of its items."""

    loc: Loc
    item_locs: list

    def loc_of(self, index: int) -> Loc:
        return self.item_locs[index] if 0 <= index < len(self.item_locs) else self.loc


def loc_of(value: Any, default: Loc) -> Loc:
    """The position of a mapping/sequence value, else ``default``."""
    return getattr(value, "loc", default)


def _short(tag: str) -> str:
    return "!!" + tag[len(_CORE):] if tag.startswith(_CORE) else tag


def _loc(mark) -> Loc:
    return Loc(mark.line + 1, mark.column + 1)


class _Converter:
    def __init__(self, path: str):
        self.path = path
        self.count = 0
        self.stack: set[int] = set()
        self.scalar = yaml.constructor.SafeConstructor()

    def fail(self, node, message: str, hint: str | None = None):
        loc = _loc(node.start_mark)
        raise InputError(Diagnostic(self.path, loc.line, loc.col, message, hint))

    def convert(self, node):
        self.count += 1
        if self.count > MAX_NODES:
            self.fail(node, f"document expands to more than {MAX_NODES} nodes", "alias bomb?")
        if isinstance(node, yaml.ScalarNode):
            if node.tag not in _SCALAR_TAGS and node.tag != _CORE + "timestamp":
                self.fail(node, f"YAML tag '{_short(node.tag)}' is not allowed", "only plain YAML values")
            if node.tag == _CORE + "timestamp":
                return node.value
            return self.scalar.construct_object(node, deep=True)
        if id(node) in self.stack:
            self.fail(node, "recursive alias")
        self.stack.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                if node.tag != _CORE + "seq":
                    self.fail(node, f"YAML tag '{_short(node.tag)}' is not allowed")
                out = YList(self.convert(item) for item in node.value)
                out.loc = _loc(node.start_mark)
                out.item_locs = [_loc(item.start_mark) for item in node.value]
                return out
            if node.tag != _CORE + "map":
                self.fail(node, f"YAML tag '{_short(node.tag)}' is not allowed")
            out = YMap()
            out.loc = _loc(node.start_mark)
            out.key_locs, out.value_locs = {}, {}
            for key_node, value_node in node.value:
                if key_node.tag == _CORE + "merge":
                    self.fail(key_node, "YAML merge keys ('<<') are not supported")
                if not isinstance(key_node, yaml.ScalarNode):
                    self.fail(key_node, "mapping keys must be plain scalars")
                key = self.convert(key_node)
                if key in out:
                    first = out.key_locs[key]
                    self.fail(key_node, f"duplicate key '{key}'", f"first defined at line {first.line}")
                out[key] = self.convert(value_node)
                out.key_locs[key] = _loc(key_node.start_mark)
                out.value_locs[key] = _loc(value_node.start_mark)
            return out
        finally:
            self.stack.discard(id(node))


def read_text(path: str | Path) -> str:
    """Read a UTF-8 text file or raise a one-line :class:`InputError`."""
    p = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(Diagnostic(p, 1, 1, "no such file")) from None
    except IsADirectoryError:
        raise InputError(Diagnostic(p, 1, 1, "is a directory, not a file")) from None
    except OSError as exc:
        raise InputError(Diagnostic(p, 1, 1, f"cannot read file: {exc.strerror}")) from None
    if b"\x00" in data:
        raise InputError(Diagnostic(p, 1, 1, "binary file, expected YAML text"))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(Diagnostic(p, line, 1, "file is not UTF-8 text")) from None


def parse_yaml(text: str, path: str = "<string>") -> Any:
    """Parse one YAML document safely into :class:`YMap`/:class:`YList`/scalars."""
    if not text.strip():
        raise InputError(Diagnostic(path, 1, 1, "empty file"))
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        raise InputError(Diagnostic(path, line, col, f"YAML syntax error: {exc.problem or exc}")) from None
    except yaml.YAMLError as exc:  # e.g. several documents in one stream
        raise InputError(Diagnostic(path, 1, 1, f"YAML error: {exc}")) from None
    if node is None:
        raise InputError(Diagnostic(path, 1, 1, "empty document"))
    return _Converter(path).convert(node)


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file; every failure is an :class:`InputError`."""
    return parse_yaml(read_text(path), str(path))
