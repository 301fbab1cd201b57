"""Input errors with a source location: ``path:line:col: error: message``.

Every piece of user input (a mission, a scene, a log, a CLI argument) that is
wrong becomes one :class:`Diagnostic`; a loader collects all of them and
raises one :class:`InputError`, which the CLI prints line by line and exits
with code 2 -- never a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Diagnostic:
    """One problem in one input file. ``line`` and ``col`` are 1-based."""

    path: str
    line: int
    col: int
    message: str
    hint: str | None = None

    def __str__(self) -> str:
        from .terminal import printable  # the path and message may quote hostile input

        text = f"{self.path}:{self.line}:{self.col}: error: {self.message}"
        if self.hint:
            text += f" ({self.hint})"
        return printable(text)


class InputError(Exception):
    """Bad user input: one or more diagnostics. CLI exit code 2."""

    def __init__(self, diagnostics: list[Diagnostic] | Diagnostic):
        if isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


class UsageError(Exception):
    """A bad command-line argument that is no file's fault (``reparto skills
    nosuchskill``): the CLI prints ``reparto SUBCOMMAND: error: ...``, exit 2."""

    def __init__(self, message: str, hint: str | None = None):
        self.message, self.hint = message, hint
        super().__init__(message + (f" ({hint})" if hint else ""))


class LogWriteError(Exception):
    """The run's log could not be written (disk full, file too large, the
    writer process died). The runner stops the mission with outcome ERROR
    and this one-line message as its reason (``log: no space left on device
    writing runs/.../log.mcap``); what was written stays readable."""


def describe_write_error(exc: BaseException, path: str) -> str:
    """One line naming why writing ``path`` failed: ``log: <cause> writing <path>``."""
    if isinstance(exc, LogWriteError):
        return str(exc)
    if isinstance(exc, OSError) and exc.strerror:
        cause = exc.strerror[0].lower() + exc.strerror[1:]
    else:
        cause = f"{type(exc).__name__}: {exc}"
    return f"log: {cause} writing {path}"
