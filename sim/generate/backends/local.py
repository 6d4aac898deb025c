"""Local backend: a pool of spawned worker processes on this machine, one shard per task.

Workers start with ``spawn`` (a process forked after it made an OSMesa context hangs) and each
keeps one renderer. They are recycled by running the shards in batches of ``TASKS_PER_WORKER``
per worker, each batch on a fresh pool (``ProcessPoolExecutor``'s own ``max_tasks_per_child``
deadlocks on Python 3.11 when a worker retires: seen here, the run stalled after 8 shards).
A worker's error comes back as a ShardFailure naming the shard (``sim.generate.worker.run_shard``).
Workers stay in the driver's process group and die with the driver: the kernel kills them when
it exits (``PR_SET_PDEATHSIG``), and a watchdog thread exits when the parent changes.

A worker builds its state (catalogue, renderer and OpenGL context:
``sim.generate.shard.worker_state``) when it starts, before its first task.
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

from sim.generate.config import GenerateConfig
from sim.generate.worker import ShardFailure, run_shard

TASKS_PER_WORKER = 8
_PROGRESS = None


def _init_worker(progress_queue, parent_pid: int, config: GenerateConfig) -> None:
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
    from sim.generate.shard import worker_state

    try:
        worker_state(config)
    except Exception:  # tried again by the first task, whose ShardFailure names the shard
        return


def _task(config: GenerateConfig, k: int) -> dict:
    return run_shard(config, k, progress=lambda n: _PROGRESS.put(("frames", n)))


def run_local(config: GenerateConfig, todo: list[int],
              on_frames: Callable[[int], None]) -> None:
    """Generate the shards ``todo`` on pools of spawned workers; ``on_frames(n)``: n more
    frames are done."""
    workers = min(config.workers or os.cpu_count() or 1, max(1, len(todo)))
    batch = workers * TASKS_PER_WORKER
    for start in range(0, len(todo), batch):
        _run_pool(config, todo[start:start + batch], workers, on_frames)


def _run_pool(config: GenerateConfig, shards: list[int], workers: int,
              on_frames: Callable[[int], None]) -> None:
    ctx = mp.get_context("spawn")
    progress = ctx.Queue()
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(progress, os.getpid(), config)) as pool:
        shard_of = {pool.submit(_task, config, k): k for k in shards}
        pending = set(shard_of)
        try:
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                _drain(progress, on_frames)
                for future in done:
                    try:
                        future.result()  # raises the worker's ShardFailure
                    except BrokenProcessPool:
                        raise ShardFailure(shard_of[future], "its worker process died "
                                           "(killed, out of memory or crashed)") from None
        except BaseException:
            for future in pending:
                future.cancel()
            raise
        _drain(progress, on_frames)


def _drain(progress, on_frames: Callable[[int], None]) -> None:
    """Hand the workers' messages so far (("frames", n)) to ``on_frames``."""
    while True:
        try:
            message = progress.get_nowait()
        except queue.Empty:
            return
        match message:
            case ("frames", int(n)):
                on_frames(n)
            case _:
                raise ValueError(f"unexpected message from a worker: {message!r}")
