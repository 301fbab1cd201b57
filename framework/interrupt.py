"""Waiting until Ctrl-C: SIGINT or SIGTERM end a wait cleanly.

``reparto view`` and ``reparto run --view`` serve until the user stops them.
A shell starts background jobs with SIGINT ignored, so the wait sets both
handlers itself (each raises :class:`KeyboardInterrupt`, which ends the
block without a traceback) and gives the previous handlers back after.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator


@contextlib.contextmanager
def until_interrupted() -> Iterator[None]:
    """Run the block until SIGINT or SIGTERM arrives (or it ends by itself);
    the signals' previous handlers are restored on the way out. Clean-up
    that must run before they are restored goes in the block's own ``finally``."""

    def stop(_signum, _frame):
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    except KeyboardInterrupt:
        pass
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
