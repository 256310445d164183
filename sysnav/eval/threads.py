"""Native thread pools sized for processes that each own one core.

numpy's OpenBLAS (and OpenMP or MKL where a library brings them) starts a thread per core in
every process. Two evaluation workers on two cores then run four BLAS threads, which spin
while they wait and take time from the other worker: 50 ``apartment-6`` episodes took 127 s
with two workers and 113 s with one BLAS thread each, with the same result lines. The sizes
are set in the environment a child process starts with, since a pool's size is read when
its library loads; a size the user set is left alone.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def thread_environment(threads: int, env: dict[str, str] | None = None) -> dict[str, str]:
    """``env`` (the process's own by default) with each pool's size set to ``threads``
    where it is not set already."""
    out = dict(os.environ if env is None else env)
    for name in THREAD_VARIABLES:
        out.setdefault(name, str(threads))
    return out


@contextmanager
def child_threads(threads: int) -> Iterator[None]:
    """Processes started inside the block (``multiprocessing`` spawns them with this
    process's environment) size their pools to ``threads``."""
    before = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update(thread_environment(threads, {k: v for k, v in before.items()
                                                   if v is not None}))
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
