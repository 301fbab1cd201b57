"""Whether a module's ``warm_up()`` leaves a run nothing to dispatch for
the first time: in a fresh process (the suite's own process has long
dispatched everything), warm up, note every numba kernel's signatures,
run ``run`` (code using the module as ``mod``) and note them again."""

import json
import subprocess
import sys
import textwrap

_SCRIPT = """
import importlib, json
mod = importlib.import_module({module!r})

def signatures():
    return {{
        k: sorted(map(str, v.signatures))
        for k, v in vars(mod).items()
        if hasattr(v, "signatures") and hasattr(v, "py_func")
    }}

warm_s = mod.warm_up()
before = signatures()
{run}
print(json.dumps({{"warm_s": warm_s, "before": before, "after": signatures()}}))
"""


def kernels_before_and_after(module: str, run: str) -> dict:
    """``{"warm_s", "before", "after"}``: the warm-up's seconds and each
    kernel's signatures after it and after the run."""
    code = _SCRIPT.format(module=module, run=textwrap.dedent(run))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])
