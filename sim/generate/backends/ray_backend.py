"""Ray backend: one task per shard on a Ray cluster (or a local Ray started for the run).

Tasks are retried (``max_retries``) and their worker processes recycled (``max_calls``); a
retried shard is regenerated whole, and since shard k depends only on (seed, k), a retry or a
resume gives the same arrays. The output folder must be shared by all nodes.
"""

from __future__ import annotations

from collections.abc import Callable

from sim.generate.config import GenerateConfig
from sim.generate.worker import ShardFailure, describe_error, run_shard

MAX_RETRIES = 3
MAX_CALLS = 8


def _task(config: GenerateConfig, k: int) -> dict:
    return run_shard(config, k)


def run_ray(config: GenerateConfig, todo: list[int], on_frames: Callable[[int], None]) -> None:
    if not todo:
        return
    try:
        import ray
    except ImportError:
        raise SystemExit("sim-generate: error: --backend ray needs ray "
                         "(pip install 'rotsim[ray]')") from None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=config.ray_address, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"LP_NUM_THREADS": "1"}})
    task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, max_calls=MAX_CALLS)(_task)
    try:
        pending = {task.remote(config, k): k for k in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                try:
                    sidecar = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:  # the worker's ShardFailure inside
                    cause = exc.cause
                    raise (cause if isinstance(cause, ShardFailure) else
                           ShardFailure(pending[ref], describe_error(cause))) from None
                on_frames(sidecar["frames"])
                del pending[ref]
    finally:
        if started_here:
            ray.shutdown()
