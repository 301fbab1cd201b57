"""Text from missions, logs and plugins, made safe to print on a terminal.

A node name, a feedback line or a log message may hold control characters:
ANSI/OSC escape sequences that clear the screen, set the window title or
paint a fake "mission SUCCESS". :func:`printable` shows every C0 and C1
control character, DEL, and the Unicode line/paragraph separators and
bidirectional overrides, and lone surrogates (which no terminal
encoding can write) as a visible escape (``\\x1b``, ``\\u202e``), so the
text reads the same and does nothing. Newlines (and tabs) are kept only
where the caller prints several lines on purpose. Every terminal output of
the CLI goes through it (diagnostics, show, run, replay, validate, skills);
the HTML report escapes for HTML instead.
"""

from __future__ import annotations

import re

_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u202a-\u202e\u2066-\u2069\ud800-\udfff]")
_CONTROL_ONE_LINE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u202a-\u202e\u2066-\u2069\ud800-\udfff]")


def _escape(m: re.Match) -> str:
    c = ord(m.group())
    return f"\\x{c:02x}" if c <= 0xFF else f"\\u{c:04x}"


def printable(text: object, multiline: bool = False) -> str:
    """``text`` with its control characters shown as escapes; with
    ``multiline`` newlines and tabs stay as they are."""
    s = text if isinstance(text, str) else str(text)
    return (_CONTROL if multiline else _CONTROL_ONE_LINE).sub(_escape, s)
