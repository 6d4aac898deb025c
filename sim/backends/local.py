"""Local backend: a pool of spawned worker processes on this machine, one shard per task.

Workers start with ``spawn`` (a process forked after it made an OSMesa context hangs) and each
keeps one renderer. They are recycled by running the shards in batches of ``TASKS_PER_WORKER``
per worker, each batch on a fresh pool (``ProcessPoolExecutor``'s own ``max_tasks_per_child``
deadlocks on Python 3.11 when a worker retires: seen here, the run stalled after 8 shards).
A worker's error comes back as a ShardError naming the shard (``sim.driver.run_shard``).
Workers stay in the driver's process group and die with the driver: the kernel kills them when
it exits (``PR_SET_PDEATHSIG``), and a watchdog thread exits when the parent changes.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from sim.config import GenerateConfig
from sim.driver import ShardError, run_shard

TASKS_PER_WORKER = 8
_PROGRESS = None


def _init_worker(progress_queue, parent_pid: int) -> None:
    global _PROGRESS
    _PROGRESS = progress_queue
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass

    def watchdog():
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watchdog, daemon=True).start()


def _task(config: GenerateConfig, k: int) -> dict:
    return run_shard(config, k, progress=_PROGRESS.put)


def run_local(config: GenerateConfig, todo: list[int], on_frames: Callable[[int], None]) -> None:
    workers = min(config.workers or os.cpu_count() or 1, max(1, len(todo)))
    batch = workers * TASKS_PER_WORKER
    for start in range(0, len(todo), batch):
        _run_pool(config, todo[start:start + batch], workers, on_frames)


def _run_pool(config: GenerateConfig, shards: list[int], workers: int,
              on_frames: Callable[[int], None]) -> None:
    ctx = mp.get_context("spawn")
    progress = ctx.Queue()
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(progress, os.getpid())) as pool:
        shard_of = {pool.submit(_task, config, k): k for k in shards}
        pending = set(shard_of)
        try:
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                _drain(progress, on_frames)
                for future in done:
                    try:
                        future.result()  # raises the worker's ShardError
                    except BrokenProcessPool:
                        raise ShardError(shard_of[future], "its worker process died (killed, "
                                         "out of memory or crashed)") from None
        except BaseException:
            for future in pending:
                future.cancel()
            raise
        _drain(progress, on_frames)


def _drain(progress, on_frames) -> None:
    while True:
        try:
            on_frames(progress.get_nowait())
        except queue.Empty:
            return
