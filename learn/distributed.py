"""Data-parallel training on CPU (torchrun + gloo): process group, global batches, sync BN.

Under ``torchrun --nproc_per_node=P`` each rank reads its own 1/P of every global batch, so a
P-process run sees the same batches as a one-process run with the same ``--batch-size``; batch
norm statistics are reduced over the global batch (torch's SyncBatchNorm is GPU-only).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist
from torch import nn
from torch.distributed.nn.functional import all_reduce


@dataclass(frozen=True)
class World:
    rank: int = 0
    size: int = 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_world(device: str = "cpu") -> World:
    """Join the torchrun process group when launched by torchrun (gloo on the CPU, nccl on
    GPUs), else a world of 1."""
    if "WORLD_SIZE" not in os.environ or int(os.environ["WORLD_SIZE"]) == 1:
        return World()
    if not dist.is_initialized():
        gpu = device == "cuda" or (device == "auto" and torch.cuda.is_available())
        if gpu:
            torch.cuda.set_device(int(os.environ.get("LOCAL_RANK", 0)))
        dist.init_process_group("nccl" if gpu else "gloo")
    return World(dist.get_rank(), dist.get_world_size())


def sum_over_ranks(values: list[float], world: World) -> list[float]:
    """Element-wise sum of a few numbers over all ranks (float64)."""
    if world.size == 1:
        return list(values)
    on = "cuda" if dist.get_backend() == "nccl" else "cpu"
    t = torch.tensor(values, dtype=torch.float64, device=on)
    dist.all_reduce(t)
    return t.cpu().tolist()


class GlobalBatchSampler(torch.utils.data.Sampler):
    """Batches of ``(epoch, index)`` keys: a permutation seeded by (seed, epoch) cut into global
    batches of ``batch_size`` (the incomplete last one dropped when ``drop_last``), of which this
    rank takes every ``world.size``-th element. The epoch travels in the key so that dataset
    copies in persistent DataLoader workers sample points for the right epoch."""

    def __init__(self, n: int, batch_size: int, seed: int, world: World = World(),
                 shuffle: bool = True, drop_last: bool = True):
        if batch_size % world.size:
            raise ValueError(f"--batch-size {batch_size}: must be a multiple of the "
                             f"{world.size} processes")
        self.n, self.batch_size, self.seed, self.world = n, batch_size, seed, world
        self.shuffle, self.drop_last = shuffle, drop_last
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def global_batches(self) -> list[np.ndarray]:
        order = (np.random.default_rng([self.seed, self.epoch]).permutation(self.n)
                 if self.shuffle else np.arange(self.n))
        stop = self.n - self.n % self.batch_size if self.drop_last else self.n
        return [order[i:i + self.batch_size] for i in range(0, stop, self.batch_size)]

    def __iter__(self) -> Iterator[list[tuple[int, int]]]:
        for batch in self.global_batches():
            mine = batch[self.world.rank::self.world.size]
            if len(mine):
                yield [(self.epoch, int(i)) for i in mine]

    def __len__(self) -> int:
        return sum(1 for b in self.global_batches() if len(b) > self.world.rank)


class SyncBatchNorm1d(nn.BatchNorm1d):
    """BatchNorm1d whose training statistics are those of the global batch over all ranks.

    The per-channel sums are all-reduced with an autograd-aware reduction, so the gradient is
    that of batch norm over the global batch. Input (M, C)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not (self.training and dist.is_initialized() and dist.get_world_size() > 1):
            return super().forward(x)
        stats = torch.cat([x.sum(0), (x * x).sum(0), x.new_tensor([x.shape[0]])])
        stats = all_reduce(stats)
        c = x.shape[1]
        count = stats[-1]
        mean = stats[:c] / count
        var = (stats[c:2 * c] / count - mean * mean).clamp_min(0.0)
        with torch.no_grad():
            self.num_batches_tracked.add_(1)
            m = self.momentum
            self.running_mean.mul_(1 - m).add_(m * mean.detach())
            self.running_var.mul_(1 - m).add_(m * var.detach() * count / (count - 1))
        y = (x - mean) / torch.sqrt(var + self.eps)
        return y * self.weight + self.bias if self.affine else y


def convert_sync_batchnorm(model: nn.Module) -> nn.Module:
    """Turn every BatchNorm1d of ``model`` into a SyncBatchNorm1d, in place (same state)."""
    for module in model.modules():
        if type(module) is nn.BatchNorm1d:
            module.__class__ = SyncBatchNorm1d
    return model
