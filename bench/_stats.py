"""How every timed benchmark figure is reported: median and spread.

A timed figure is measured several times; its value is the **median** (the
goals in ``_goals.py`` are judged on it), and beside it goes
``<key>_spread``: ``{"min", "max", "n", "fastest"}`` (``fastest`` is the
best sample: the smallest time or the largest rate). The machine is shared,
so one run's fastest sample says more about the neighbours than the code.
A figure judged against a goal from a few noisy samples (the live view's
pairs) also gets a confidence interval of its median
(:func:`median_ci`), so a reader sees whether the goal holds.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Iterable


def spread(samples: Iterable[float], higher_is_better: bool, digits: int = 4) -> dict:
    """``{"median", "min", "max", "n", "fastest"}`` of the samples, rounded
    to ``digits`` significant digits."""
    xs = [float(x) for x in samples]
    if not xs:
        raise ValueError("no samples")
    r = lambda x: float(f"{x:.{digits}g}")  # noqa: E731
    return {
        "median": r(statistics.median(xs)),
        "min": r(min(xs)),
        "max": r(max(xs)),
        "n": len(xs),
        "fastest": r(max(xs) if higher_is_better else min(xs)),
    }


def median_ci(samples: Iterable[float], level: float = 0.95, resamples: int = 9999, seed: int = 0) -> list[float]:
    """``[low, high]``: a ``level`` confidence interval of the samples'
    median, by the percentile bootstrap (``scipy.stats.bootstrap``, its
    generator seeded with ``seed``: the same samples give the same
    interval). One sample, or all equal: the interval is that value."""
    import numpy as np
    from scipy import stats

    xs = np.asarray([float(x) for x in samples])
    if not len(xs):
        raise ValueError("no samples")
    if np.all(xs == xs[0]):  # no spread to resample (the bootstrap would divide by it)
        return [float(xs[0]), float(xs[0])]
    res = stats.bootstrap(
        (xs,),
        np.median,
        confidence_level=level,
        n_resamples=resamples,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def figure(out: dict, key: str, samples: Iterable[float], higher_is_better: bool, digits: int = 4) -> float:
    """Put the median of ``samples`` under ``out[key]`` and their spread
    under ``out[key + "_spread"]``; returns the median."""
    s = spread(samples, higher_is_better, digits)
    out[key] = s.pop("median")
    out[key + "_spread"] = s
    return out[key]


def time_calls(
    fn: Callable[[], object], repeats: int, warmup: int = 1, clock: Callable[[], float] = time.perf_counter
) -> list[float]:
    """Seconds of ``repeats`` calls of ``fn`` after ``warmup`` untimed ones,
    by ``clock`` (the wall clock; ``time.process_time`` for CPU seconds)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return times
