"""until_interrupted: SIGINT or SIGTERM end the block cleanly and the previous handlers come back."""

import os
import signal

import pytest
from reparto.framework.interrupt import until_interrupted


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_block_and_the_handlers_are_restored(signum):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    reached, cleaned = [], []
    with until_interrupted():
        try:
            os.kill(os.getpid(), signum)  # delivered at the next bytecode: raises KeyboardInterrupt here
            reached.append("after the signal")
        finally:
            cleaned.append(True)
    assert reached == [] and cleaned == [True]
    assert {s: signal.getsignal(s) for s in before} == before


def test_a_block_that_ends_by_itself_is_left_as_it_is():
    with until_interrupted():
        value = 1 + 1
    assert value == 2
    with pytest.raises(ValueError):  # other exceptions are not swallowed
        with until_interrupted():
            raise ValueError("not an interrupt")
