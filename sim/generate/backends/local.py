"""Local backend: a pool of spawned worker processes on this machine, one shard per task.

Workers start with ``spawn`` (a process forked after it made an OSMesa context hangs) and each
keeps one renderer. They are recycled by running the shards in batches of ``TASKS_PER_WORKER``
per worker, each batch on a fresh pool (``ProcessPoolExecutor``'s own ``max_tasks_per_child``
deadlocks on Python 3.11 when a worker retires: seen here, the run stalled after 8 shards).
A worker's error comes back as a ShardFailure naming the shard (``sim.generate.worker.run_shard``).
Workers stay in the driver's process group and die with the driver: the kernel kills them when
it exits (``PR_SET_PDEATHSIG``), and a watchdog thread exits when the parent changes.

A worker builds its state (catalogue, renderer and OpenGL context:
``sim.generate.shard.worker_state``) when it starts and then says so on the progress queue, so
the driver learns when the first pool is ready to render (its start-up, in the manifest).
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
    progress_queue.put(("ready", time.time(), time.process_time()))


def _task(config: GenerateConfig, k: int) -> dict:
    return run_shard(config, k, progress=lambda n: _PROGRESS.put(("frames", n)))


OnReady = Callable[[float, float], None]


def run_local(config: GenerateConfig, todo: list[int], on_frames: Callable[[int], None],
              on_ready: OnReady = lambda t, cpu: None) -> None:
    """Generate the shards ``todo`` on pools of spawned workers. ``on_frames(n)``: n more
    frames are done; ``on_ready(t, cpu)``: every worker of the first pool has built its state,
    the last at epoch time t (seconds), the slowest after cpu seconds of its CPU time."""
    workers = min(config.workers or os.cpu_count() or 1, max(1, len(todo)))
    batch = workers * TASKS_PER_WORKER
    for start in range(0, len(todo), batch):
        _run_pool(config, todo[start:start + batch], workers, on_frames,
                  on_ready if start == 0 else lambda t, cpu: None)


def _run_pool(config: GenerateConfig, shards: list[int], workers: int,
              on_frames: Callable[[int], None], on_ready: OnReady) -> None:
    ctx = mp.get_context("spawn")
    progress = ctx.Queue()
    ready: list[tuple[float, float]] = []

    def on_worker_ready(t: float, cpu: float) -> None:
        ready.append((t, cpu))
        if len(ready) == workers:
            on_ready(max(t for t, _ in ready), max(cpu for _, cpu in ready))

    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(progress, os.getpid(), config)) as pool:
        shard_of = {pool.submit(_task, config, k): k for k in shards}
        pending = set(shard_of)
        try:
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                _drain(progress, on_frames, on_worker_ready)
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
        _drain(progress, on_frames, on_worker_ready)


def _drain(progress, on_frames: Callable[[int], None], on_ready: OnReady) -> None:
    """Hand the workers' messages so far to their callbacks: ("frames", n), ("ready", t,
    cpu)."""
    while True:
        try:
            message = progress.get_nowait()
        except queue.Empty:
            return
        match message:
            case ("frames", int(n)):
                on_frames(n)
            case ("ready", float(t), float(cpu)):
                on_ready(t, cpu)
            case _:
                raise ValueError(f"unexpected message from a worker: {message!r}")
