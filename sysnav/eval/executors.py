"""Executors: where evaluation jobs run. Local worker processes (the default) or Ray.

The local executor keeps its own worker processes rather than a ``ProcessPoolExecutor``: a
worker that dies (a segfault in a native library, the OOM killer) or overruns the wall-clock
limit costs only its own episode, which is recorded as an error, and a fresh worker takes
its place. Workers ignore SIGINT so that Ctrl-C reaches the parent alone, and they exit when
the parent goes away.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from sysnav.errors import SysNavInputError
from sysnav.eval.job import EvalJob, failed_result, run_job
from sysnav.eval.threads import child_threads

OnResult = Callable[[dict[str, Any]], None]


Admit = Callable[[EvalJob], EvalJob]


class Executor(Protocol):
    """Runs jobs, handing each result to ``on_result`` as it arrives; ``admit`` sees each job
    the moment it is handed to a worker (after the results before it), and may change it."""

    def run(self, jobs: Iterable[EvalJob], on_result: OnResult,
            admit: Admit | None = None) -> None: ...


def _worker(conn: Connection, threads: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import torch
        torch.set_num_threads(threads)
    except ImportError:
        pass
    parent = os.getppid()
    while True:
        if not conn.poll(1.0):
            if os.getppid() != parent:
                return
            continue
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        try:
            conn.send(run_job(job))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Slot:
    proc: Any
    conn: Connection
    job: EvalJob | None = None
    started: float = 0.0


class LocalExecutor:
    """``workers`` processes on this machine, one episode at a time each."""

    def __init__(self, workers: int = 1, episode_timeout_s: float = 1800.0,
                 threads_per_worker: int = 1) -> None:
        if workers < 1:
            raise SysNavInputError(f"--workers must be at least 1, got {workers}")
        self.workers = workers
        self.timeout = episode_timeout_s
        self.threads = threads_per_worker
        self.ctx = mp.get_context("spawn")

    def _spawn(self) -> _Slot:
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker, args=(child, self.threads), daemon=True)
        with child_threads(self.threads):
            proc.start()
        child.close()
        return _Slot(proc, parent)

    @staticmethod
    def _kill(slot: _Slot) -> None:
        if slot.proc.is_alive():
            slot.proc.kill()
        slot.proc.join(5)
        slot.conn.close()

    def run(self, jobs: Iterable[EvalJob], on_result: OnResult,
            admit: Admit | None = None) -> None:
        queue = list(jobs)[::-1]
        slots = [self._spawn() for _ in range(min(self.workers, max(len(queue), 1)))]
        try:
            while True:
                for slot in slots:
                    if slot.job is None and queue:
                        job = queue.pop()
                        slot.job, slot.started = (admit(job) if admit else job), \
                            time.monotonic()
                        slot.conn.send(slot.job)
                busy = [s for s in slots if s.job is not None]
                if not busy:
                    break
                ready = wait([s.conn for s in busy] + [s.proc.sentinel for s in busy],
                             timeout=5.0)
                for i, slot in enumerate(slots):
                    if slot.job is None:
                        continue
                    result = None
                    if slot.conn in ready:
                        try:
                            result = slot.conn.recv()
                        except (EOFError, OSError):
                            result = None
                    if result is not None:
                        slot.job = None
                        on_result(result)
                        continue
                    dead = slot.proc.sentinel in ready or not slot.proc.is_alive()
                    late = time.monotonic() - slot.started > self.timeout
                    if dead or late:
                        why = (f"worker exceeded the {self.timeout:.0f} s wall-clock limit"
                               if late and not dead else
                               f"worker process died (exit code {slot.proc.exitcode})")
                        job = slot.job
                        self._kill(slot)
                        slots[i] = self._spawn()
                        on_result(failed_result(job, why))
        finally:
            for slot in slots:
                if slot.proc.is_alive():
                    try:
                        slot.conn.send(None)
                    except (BrokenPipeError, OSError):
                        pass
            deadline = time.monotonic() + 2.0
            for slot in slots:
                slot.proc.join(max(deadline - time.monotonic(), 0.0))
                self._kill(slot)


def _ray_job(job: EvalJob) -> dict[str, Any]:
    import torch
    torch.set_num_threads(1)
    return run_job(job)


class RayExecutor:
    """Ray tasks, one CPU each: ``ray.init`` joins ``RAY_ADDRESS`` when set, else starts a
    local cluster. Jobs carry their world documents, so nodes need no shared files."""

    def __init__(self, workers: int | None = None, episode_timeout_s: float = 1800.0) -> None:
        try:
            import ray
        except ImportError:
            raise SysNavInputError("--executor ray needs Ray: pip install 'sysnav[ray]'") \
                from None
        self.ray = ray
        self.workers = workers
        self.timeout = episode_timeout_s

    def run(self, jobs: Iterable[EvalJob], on_result: OnResult,
            admit: Admit | None = None) -> None:
        ray = self.ray
        if not ray.is_initialized():
            address = os.environ.get("RAY_ADDRESS")
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if not address and self.workers:
                kw["num_cpus"] = self.workers
            ray.init(address=address or None, **kw)
        task = ray.remote(num_cpus=1, max_retries=0)(_ray_job)
        queue = list(jobs)[::-1]
        limit = self.workers or int(ray.available_resources().get("CPU", 1))
        pending: dict[Any, tuple[EvalJob, float]] = {}
        try:
            while queue or pending:
                while queue and len(pending) < max(limit, 1):
                    job = queue.pop()
                    job = admit(job) if admit else job
                    pending[task.remote(job)] = (job, time.monotonic())
                done, _ = ray.wait(list(pending), num_returns=1, timeout=5.0)
                for ref in done:
                    job, _start = pending.pop(ref)
                    try:
                        on_result(ray.get(ref))
                    except ray.exceptions.RayError as exc:
                        on_result(failed_result(job, f"Ray task failed: "
                                                     f"{type(exc).__name__}: {exc}"[:500]))
                now = time.monotonic()
                for ref, (job, started) in list(pending.items()):
                    if now - started > self.timeout:
                        ray.cancel(ref, force=True)
                        pending.pop(ref)
                        on_result(failed_result(job, f"exceeded the {self.timeout:.0f} s "
                                                     f"wall-clock limit"))
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)


def make_executor(name: str, workers: int, episode_timeout_s: float) -> Executor:
    if name == "local":
        return LocalExecutor(workers, episode_timeout_s)
    if name == "ray":
        return RayExecutor(workers, episode_timeout_s)
    raise SysNavInputError(f"unknown executor {name!r}; choose from local, ray")
