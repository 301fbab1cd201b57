"""Where a run's log and report go, checked before the mission starts.

A log path that cannot work (a directory, a file that is not a Reparto log,
a name too long for the file system, a lone surrogate, a full disk) is one
``InputError`` line before the simulator's start-up, not a traceback from
the writer process minutes later. Nothing the user did not name is
overwritten: an existing Reparto log only with ``force``, any other existing
file never; the default run folder is made unique; each report is named
after its log (``log.mcap`` -> ``log.report.html``), so two logs in one
folder keep two reports.
"""

from __future__ import annotations

import os
import re
from datetime import UTC, datetime
from pathlib import Path

from mcap.records import Header
from mcap.stream_reader import StreamReader

from ..errors import Diagnostic, InputError
from .schemas import LIBRARY

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
MAX_FOLDER_NAME = 80
"""Characters of a mission's name kept in its default run folder's name."""


def safe_stem(name: str) -> str:
    """A mission's name as a file name: ``[A-Za-z0-9._-]``, at most
    :data:`MAX_FOLDER_NAME` characters, never empty, never a path."""
    return _UNSAFE.sub("_", name).strip("._")[:MAX_FOLDER_NAME] or "mission"


def default_log_path(mission_name: str, runs_dir: str | os.PathLike = "runs") -> Path:
    """``runs/<UTC time>-<mission name>/log.mcap``, the name reduced to safe
    characters and cut, the folder new (``-2``, ``-3``... when taken)."""
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    name = safe_stem(mission_name)
    folder = Path(runs_dir) / f"{stamp}-{name}"
    n = 1
    while os.path.lexists(folder):
        n += 1
        folder = Path(runs_dir) / f"{stamp}-{name}-{n}"
    return folder / "log.mcap"


def report_path_for(log_path: str | os.PathLike) -> Path:
    """The HTML report beside a log, named after it: ``a.mcap`` -> ``a.report.html``."""
    p = Path(log_path)
    return p.with_name(p.stem + ".report.html")


def is_reparto_log(path: str | os.PathLike) -> bool:
    """Whether ``path`` starts like a log Reparto wrote (MCAP, our library)."""
    try:
        with open(path, "rb") as f:
            record = next(iter(StreamReader(f, record_size_limit=1 << 20).records), None)
    except Exception:  # noqa: BLE001 - anything unreadable is not our log
        return False
    return isinstance(record, Header) and record.library.startswith(LIBRARY)


def check_log_path(path: str | os.PathLike, *, force: bool = False, arg: str = "--log") -> Path:
    """Check that a new log can be written at ``path`` (creating its folder);
    InputError naming ``arg`` otherwise. Returns the path."""
    text = os.fspath(path)

    def bad(message: str, hint: str | None = None) -> InputError:
        return InputError(Diagnostic(arg, 1, 1, f"{_printable(text)}: {message}", hint))

    try:
        encoded = os.fsencode(text)
    except UnicodeEncodeError:
        raise bad(
            "not a valid file name here (it holds a lone surrogate or a character "
            "the file system's encoding cannot write)"
        ) from None
    if not text or b"\0" in encoded:
        raise bad("not a valid file name")
    p = Path(text)
    for part in p.parts:
        n = len(os.fsencode(part))
        if n > 255:
            raise bad(f"file name too long ({n} bytes; file systems allow 255)")
    if os.path.isdir(p):
        raise bad("is a directory", "name the log file, e.g. DIR/log.mcap")
    if os.path.lexists(p):
        if not os.path.isfile(p):  # a FIFO, a device, a dangling link
            raise bad("exists and is not a regular file; not overwriting it")
        if not is_reparto_log(p):
            raise bad("exists and is not a Reparto log; not overwriting it")
        if not force:
            raise bad("a log already exists here", "--force overwrites it")
    for folder in p.parents:
        if os.path.lexists(folder):
            if not os.path.isdir(folder):
                raise bad(f"cannot write the log: {_printable(os.fspath(folder))} is not a directory")
            break
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        _probe(p)
    except OSError as e:
        raise bad(f"cannot write the log: {(e.strerror or str(e)).lower()}") from None
    return p


def _probe(p: Path) -> None:
    """Write a page into the log's folder (a file of our own, removed at
    once), so a read-only or full file system is known now; an existing log
    (``force``) is only opened, and left as it is until the run starts."""
    if os.path.exists(p):
        os.close(os.open(p, os.O_WRONLY | os.O_APPEND))
        return
    probe = p.parent / f".reparto-probe-{os.getpid()}"
    fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.write(fd, b"\0" * 4096)
    finally:
        os.close(fd)
        os.unlink(probe)


def _printable(text: str) -> str:
    from ..terminal import printable

    return printable(text if len(text) <= 200 else text[:100] + "..." + text[-60:])
