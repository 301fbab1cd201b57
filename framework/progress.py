"""The live status line of ``reparto run`` on a terminal, drawn with rich.

A tick observer: mission time, tick, and the running leaf with its
feedback, redrawn at most 10 times a second on one line that rich cuts to
the terminal's width (a long feedback ends in an ellipsis instead of
wrapping into a new line per update). When the run ends the line is
redrawn once more with the outcome and stays on the screen. ``reparto run``
adds it only when stderr is a terminal.
"""

from __future__ import annotations

import time

from .observer import TickObserver
from .terminal import printable


def running_leaf(record) -> tuple[int | None, str]:
    """The first running node of a tick that finished its tick first: a
    node finishes after its children, so that is the deepest running one
    (the first running branch's leaf). ``(node id, feedback)``."""
    for node in record.nodes:
        if node.status == "RUNNING":
            return node.id, node.feedback
    return None, ""


class RichProgress(TickObserver):
    """One self-updating status line on a rich :class:`~rich.console.Console`
    (stderr by default)."""

    needs_telemetry = False
    min_period_s = 0.1

    def __init__(self, console=None):
        from rich.console import Console
        from rich.live import Live

        self.console = console if console is not None else Console(stderr=True)
        self.live = Live(
            console=self.console, auto_refresh=False, transient=False, redirect_stdout=False, redirect_stderr=False
        )
        self.names: dict[int, str] = {}
        self.last_draw = float("-inf")
        self.last_record = None

    def on_structure(self, nodes, t_s: float) -> None:
        self.names = {n.id: n.name for n in nodes}
        self.live.start()

    def on_tick(self, record, telemetry, blackboard) -> None:
        self.last_record = record
        now = time.monotonic()
        if now - self.last_draw < self.min_period_s:
            return
        self.last_draw = now
        leaf, feedback = running_leaf(record)
        self._draw(record, f"{self.names.get(leaf, '')}: {feedback}" if leaf is not None else "")

    def on_close(self, outcome) -> None:
        if self.last_record is not None:
            self._draw(self.last_record, outcome.status + (f" ({outcome.reason})" if outcome.reason else ""))
        self.live.stop()

    def _draw(self, record, text: str) -> None:
        from rich.text import Text

        line = Text()
        line.append(f"t={record.t_s:7.1f} s  tick {record.tick:6d}  ", style="bold")
        line.append(printable(text))  # a skill's feedback must not move the cursor
        line.no_wrap, line.overflow = True, "ellipsis"
        self.live.update(line, refresh=True)
