"""Safe YAML loading that remembers where every value came from.

Missions and scenes are YAML written by people, so every error must point at
a line and column. :func:`load_yaml` composes the document with PyYAML's safe
composer and converts the node graph itself, which lets it

* keep each mapping's and sequence's position (:class:`YMap`, :class:`YList`),
* reject duplicate keys (PyYAML silently keeps the last),
* reject every explicit tag outside the YAML core schema (``!!python/...``
  is reported, never constructed),
* bound alias expansion (a "billion laughs" document is an error, not an
  out-of-memory), and reject recursive aliases,
* bound what it reads before parsing: only regular files (a FIFO or
  ``/dev/zero`` is refused, never waited on), at most :data:`MAX_FILE_BYTES`,
  nested at most :data:`MAX_DEPTH` levels (deeper input is an error at its
  line, never a ``RecursionError``).
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .errors import Diagnostic, InputError

MAX_NODES = 200_000
"""Most YAML nodes one document may expand to (aliases counted each time)."""
MAX_FILE_BYTES = 256_000
"""Largest input file (mission, scene, map YAML) read, in bytes: the shipped
missions are under 3 kB; a bigger file is refused before it is parsed (PyYAML
composes some 20-60 kB a second here, so the cap also bounds the time)."""
MAX_DEPTH = 150
"""Deepest nesting of YAML mappings and sequences in one document (a mission
tree level takes about three)."""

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


class _DepthError(Exception):
    def __init__(self, mark):
        self.mark = mark


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader whose (recursive) composer stops at
    :data:`MAX_DEPTH` levels instead of overflowing the Python stack."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _DepthError(self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _short(tag: str) -> str:
    return "!!" + tag[len(_CORE) :] if tag.startswith(_CORE) else tag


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
                if not isinstance(key, str):  # `1:` and `true:` are names, not 1 == True
                    key = key_node.value
                if key in out:
                    first = out.key_locs[key]
                    self.fail(key_node, f"duplicate key '{key}'", f"first defined at line {first.line}")
                out[key] = self.convert(value_node)
                out.key_locs[key] = _loc(key_node.start_mark)
                out.value_locs[key] = _loc(value_node.start_mark)
            return out
        finally:
            self.stack.discard(id(node))


_YAML12_FLOAT = re.compile(r"[-+]?(\d[\d_]*(\.\d*)?|\.\d+)[eE][-+]?\d+")


def _plain_tag(text: str) -> str:
    """The tag PyYAML gives ``text`` written as a plain scalar."""
    return yaml.resolver.Resolver().resolve(yaml.ScalarNode, text, (True, False))


def number_hint(value: Any) -> str | None:
    """A hint for a string that YAML 1.2 would read as a number but PyYAML's
    YAML 1.1 reads as text (``1e9``, ``1.0e30``), else None."""
    if (
        isinstance(value, str)
        and _YAML12_FLOAT.fullmatch(value.strip())
        and _plain_tag(value.strip()) != _CORE + "float"
    ):
        mantissa, _, exp = value.strip().lower().partition("e")
        sign = "" if exp[:1] in "+-" else "+"
        fixed = (mantissa if "." in mantissa else mantissa + ".0") + "e" + sign + exp
        return f"YAML 1.1 reads {value!r} as text: write {fixed}, with a dot and a signed exponent"
    return None


def read_bytes(path: str | Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or a one-line
    :class:`InputError`. Opened non-blocking and checked with ``fstat``, so a
    FIFO, a device (``/dev/zero``) or a directory is refused at once."""
    p = str(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(Diagnostic(p, 1, 1, "no such file")) from None
    except IsADirectoryError:
        raise InputError(Diagnostic(p, 1, 1, "is a directory, not a file")) from None
    except OSError as exc:
        raise InputError(Diagnostic(p, 1, 1, f"cannot read {what}: {exc.strerror}")) from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        if stat.S_ISDIR(mode):
            raise InputError(Diagnostic(p, 1, 1, "is a directory, not a file"))
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(mode)
            else "a device"
            if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
            else "a socket"
            if stat.S_ISSOCK(mode)
            else "not a regular file"
        )
        raise InputError(Diagnostic(p, 1, 1, f"is {kind}, expected a regular {what}"))
    with os.fdopen(fd, "rb") as f:
        try:
            data = f.read(limit + 1)
        except OSError as exc:
            raise InputError(Diagnostic(p, 1, 1, f"cannot read {what}: {exc.strerror}")) from None
    if len(data) > limit:
        raise InputError(
            Diagnostic(p, 1, 1, f"{what} is larger than {limit:,} bytes", "the limit of a mission, scene or map file")
        )
    return data


def read_text(path: str | Path) -> str:
    """Read a UTF-8 text file (see :func:`read_bytes`) or raise a one-line
    :class:`InputError`."""
    p = str(path)
    data = read_bytes(path)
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
    if len(text) > MAX_FILE_BYTES:
        raise InputError(Diagnostic(path, 1, 1, f"text is larger than {MAX_FILE_BYTES:,} characters"))
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
    except _DepthError as exc:
        raise InputError(
            Diagnostic(path, exc.mark.line + 1, exc.mark.column + 1, f"nested more than {MAX_DEPTH} levels deep")
        ) from None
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
