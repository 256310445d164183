"""Evaluation workers and bench processes own one core each: one thread in each native pool."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from sysnav.eval.executors import LocalExecutor
from sysnav.eval.threads import THREAD_VARIABLES, child_threads, thread_environment

POOLS = ("import json; from threadpoolctl import threadpool_info; import numpy, scipy.linalg; "
         "print(json.dumps([p['num_threads'] for p in threadpool_info()]))")


def _pool_sizes(env: dict[str, str]) -> list[int]:
    out = subprocess.run([sys.executable, "-c", POOLS], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout)


def test_a_process_started_with_the_thread_environment_runs_one_blas_thread():
    plain = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    sizes = _pool_sizes(thread_environment(1, plain))
    assert sizes and all(n == 1 for n in sizes)
    assert _pool_sizes(thread_environment(1, dict(plain, OPENBLAS_NUM_THREADS="2")))[0] == 2


def test_an_evaluation_worker_starts_with_one_thread_a_pool_and_the_parent_is_untouched():
    before = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    executor = LocalExecutor(workers=1)
    slot = executor._spawn()
    try:
        raw = Path(f"/proc/{slot.proc.pid}/environ").read_bytes().split(b"\0")
        env = dict(item.decode().split("=", 1) for item in raw if b"=" in item)
        for name in THREAD_VARIABLES:
            assert env[name] == (before[name] or "1")
    finally:
        executor._kill(slot)
    assert {name: os.environ.get(name) for name in THREAD_VARIABLES} == before
    with child_threads(1):
        assert all(os.environ[name] == (before[name] or "1") for name in THREAD_VARIABLES)
    assert {name: os.environ.get(name) for name in THREAD_VARIABLES} == before
