"""An out-of-tree skill, installed only through its entry point."""

from reparto.framework.skill import Param, Port, Skill, Status


class Beep(Skill):
    """Beep `count` times, one beep a tick."""

    name = "beep"
    params = {"count": Param(int, default=2, min=1, max=5, doc="beeps")}
    writes = {"beeps": Port(int, "beeps so far")}

    def on_start(self):
        self.n = 0

    def on_tick(self):
        self.n += 1
        self.bb_set("beeps", self.n)
        return Status.SUCCESS if self.n >= self.p.count else Status.RUNNING
