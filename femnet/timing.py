"""Opt-in stage timers for benchmarks (``femnet bench``).

Library code marks its stages with ``with stage("factor"): ...``; nothing is
recorded unless a caller has opened ``with record() as times:``, so the cost
outside benchmarks is one global lookup per stage.
"""

import time
from contextlib import contextmanager

_active = None


@contextmanager
def record():
    """Collect ``{stage: seconds}`` (summed) for everything run inside."""
    global _active
    outer, _active = _active, {}
    try:
        yield _active
    finally:
        inner = _active
        _active = outer
        if outer is not None:
            for k, v in inner.items():
                outer[k] = outer.get(k, 0.0) + v


@contextmanager
def stage(name):
    if _active is None:
        yield
        return
    t0 = time.perf_counter()
    try:
        yield
    finally:
        _active[name] = _active.get(name, 0.0) + time.perf_counter() - t0
