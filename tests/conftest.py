"""Suite-wide set-up.

A job started in the background by a non-interactive shell (``cmd &``, as a
CI runner may start ``make test``) inherits SIGINT *ignored*, and an ignored
signal stays ignored across ``exec``: then the tests that press Ctrl-C on a
child process (``reparto run``, ``reparto batch``, a recorder script) would
send a signal nobody receives. A handler, unlike an ignore, is reset to the
default on ``exec``, so installing Python's own handler here gives every
child the SIGINT a terminal would.

bench/ goes on ``sys.path``: its underscore modules (the benchmark
baselines, the scripted delivery that the log tests record) are shared by
the tests and the benchmarks.
"""

import signal
import sys
from pathlib import Path

import py_trees
import pytest

# bench/ holds the scaffolding the tests share with the benchmarks (baselines, the scripted delivery)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def clean_blackboard():
    """py_trees' blackboard is process-wide: empty before and after a test
    that builds skills by hand (``pytestmark = pytest.mark.usefixtures(...)``)."""
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
