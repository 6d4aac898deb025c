"""Training loop of learn-train: Adam on the geodesic (or symmetry-aware) loss, checkpoints
every epoch (``last.pt``) and at the best validation error (``best.pt``), exact resume, CSV and
TensorBoard logs, data-parallel under torchrun.

A run's settings are a TrainConfig (learn/config.py); ``Run.create`` builds its parts from
them (datasets, batches, network, optimiser, the last checkpoint's state with ``--resume``,
the data-parallel wrapper) and ``Run.fit`` trains. A run folder holds ``last.pt``,
``best.pt``, ``metrics.csv`` (one row per epoch: losses and errors in degrees, samples per
second, seconds) and ``tb/``.
"""

from __future__ import annotations

import csv
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
from torch import nn
from tqdm import tqdm

from learn.checkpoint import CheckpointError, ObjectIdentity, load_checkpoint, save_checkpoint
from learn.config import Device, LossKind, OptimiserConfig, TrainConfig
from learn.data import (
    ConcatSegments,
    DataError,
    SegmentDataset,
    ShardSegments,
    YCBVSegments,
    read_manifest,
    split_by_group,
)
from learn.distributed import GlobalBatchSampler, World, convert_sync_batchnorm, sum_over_ranks
from learn.models import RotationNet
from learn.rotations import geodesic_distance, rotvec_to_rotmat, symmetric_geodesic_distance
from learn.segments import Augment
from sim.core.errors import ConfigError
from sim.core.flags import check_choice


class TrainingDiverged(RuntimeError):
    """The loss became NaN or infinite: the checkpoints hold the last good epoch."""


class DeviceError(RuntimeError):
    """The device asked for is not available."""


class RunFolderError(RuntimeError):
    """--out already holds a run that --resume was not asked to continue."""


def learning_rate(optimiser: OptimiserConfig, step: int, steps_per_epoch: int) -> float:
    """The rate at optimizer step ``step`` (0-based): linear warm-up from lr / warm-up steps
    to lr over ``warmup_epochs``, then constant or a cosine decay to 0 at the last step."""
    c = optimiser
    warmup = round(c.warmup_epochs * steps_per_epoch)
    if step < warmup:
        return c.lr * (step + 1) / warmup
    if c.schedule == "constant":
        return c.lr
    if c.schedule == "cosine":
        total = max(c.epochs * steps_per_epoch - warmup, 1)
        return c.lr * 0.5 * (1 + math.cos(math.pi * min(step - warmup, total) / total))
    raise AssertionError(c.schedule)


def build_datasets(config: TrainConfig) -> tuple[SegmentDataset, SegmentDataset | None]:
    """Train and validation sets, split by shard (``--data``), by sequence (``--ycbv``) or by
    scene (``--bop``)."""
    d = config.data
    if [d.data, d.ycbv, d.bop].count(None) != 2:
        raise ConfigError("give exactly one of --data DIR, --ycbv ROOT and --bop ROOT")
    if d.bop is not None:
        from learn.bop_data import bop_datasets

        return bop_datasets(config)
    if d.data is not None:
        roots = [d.data, *d.more_data]
        splits = [split_by_group(list(range(len(read_manifest(r)["shards"]))),
                                 d.val_fraction, config.seed) for r in roots]
        train_ids, val_ids = ([s[i] for s in splits] for i in (0, 1))

        def make(ids, augment: Augment) -> SegmentDataset:
            parts = [ShardSegments(r, d.object, config.options, augment, i)
                     for r, i in zip(roots, ids) if i or len(roots) == 1]
            return parts[0] if len(parts) == 1 else ConcatSegments(parts)
        val_ids = val_ids if any(val_ids) else []
    else:
        from sim.formats.ycbv_reader import YCBVideo

        data = YCBVideo(d.ycbv)
        frames = data.frame_list(d.split)
        sequences = sorted({f.split("/")[0] for f in frames})
        train_seq, val_seq = split_by_group(sequences, d.val_fraction, config.seed)
        syn = data.frame_list("data_syn") if d.with_syn else []
        train_ids = [f for f in frames if f.split("/")[0] in train_seq] + syn
        val_ids = [f for f in frames if f.split("/")[0] in val_seq]

        def make(ids, augment: Augment) -> SegmentDataset:
            return YCBVSegments(d.ycbv, d.object, ids, config.options, augment)
    train_set = make(train_ids, config.augment.build())  # augmentations for training only
    train_set.limit(d.limit)
    val_set = make(val_ids, Augment()) if val_ids else None
    return train_set, val_set


def collate_segments(batch):
    points, labels, meta = zip(*batch)
    return torch.stack(points), torch.stack(labels), list(meta)


def loader(dataset: SegmentDataset, sampler: GlobalBatchSampler, workers: int):
    return torch.utils.data.DataLoader(
        dataset, batch_sampler=sampler, collate_fn=collate_segments, num_workers=workers,
        multiprocessing_context="spawn" if workers else None, persistent_workers=workers > 0)


class RotationLoss:
    """Per-sample angle (radians) between predicted and true rotations: geodesic, or the
    minimum over the object's symmetry group (``symmetric``)."""

    def __init__(self, kind: str, symmetry: dict):
        check_choice("--loss", kind, LossKind, ValueError)
        self.kind = kind
        self.discrete = torch.tensor(symmetry["discrete"], dtype=torch.float32)
        axis = symmetry.get("axis")
        self.axis = None if axis is None else torch.tensor(axis, dtype=torch.float32)

    def __call__(self, R_pred: torch.Tensor, R_true: torch.Tensor) -> torch.Tensor:
        if self.kind == "geodesic":
            return geodesic_distance(R_pred, R_true)
        return symmetric_geodesic_distance(R_pred, R_true, self.discrete, self.axis)


@torch.no_grad()
def validation_error_deg(model: RotationNet, dataset: SegmentDataset, batch_size: int,
                         world: World, workers: int = 0) -> tuple[float, float]:
    """Mean geodesic and symmetry-aware errors in degrees over ``dataset``, in eval mode
    (points sampled as in epoch 0, so the number is repeatable); each rank scores its share."""
    sampler = GlobalBatchSampler(len(dataset), batch_size * world.size, 0, world,
                                 shuffle=False, drop_last=False)
    model.eval()
    total = [0.0, 0.0, 0.0]
    symmetric = RotationLoss("symmetric", dataset.identity().symmetry)
    device = next(model.parameters()).device
    for points, labels, _ in loader(dataset, sampler, workers):
        points, labels = points.to(device), labels.to(device)
        R_pred, R_true = model.to_rotmat(model(points)), rotvec_to_rotmat(labels)
        total[0] += float(geodesic_distance(R_pred, R_true).sum())
        total[1] += float(symmetric(R_pred, R_true).sum())
        total[2] += len(labels)
    geo, sym, n = sum_over_ranks(total, world)
    return math.degrees(geo / n), math.degrees(sym / n)


CSV_FIELDS = ["epoch", "samples", "train_loss_deg", "val_error_deg", "val_sym_error_deg",
              "samples_per_s", "seconds"]


@dataclass(eq=False)
class Run:
    """One training run in its folder, from its parts (``Run.create`` builds them): the
    datasets and the object's identity, the training batches, the network (``model``; ``net``
    is it or its data-parallel wrapper) on ``device``, the optimiser, the loss, and the
    history so far (one row per epoch; ``best``: the best validation error, degrees)."""

    config: TrainConfig
    world: World
    train_set: SegmentDataset
    val_set: SegmentDataset | None
    identity: ObjectIdentity
    sampler: GlobalBatchSampler
    train_loader: torch.utils.data.DataLoader
    device: torch.device
    model: RotationNet
    net: nn.Module
    optimizer: torch.optim.Optimizer
    loss: RotationLoss
    history: list[dict] = field(default_factory=list)
    best: float = math.inf

    @classmethod
    def create(cls, config: TrainConfig, world: World | None = None) -> Run:
        """The run of ``config``: its datasets (DataError where a symmetric loss meets an
        object without symmetry, or the batch is larger than the training set), batches,
        network (initial weights from the seed), Adam and loss; with ``--resume`` the state
        of its last.pt (RunFolderError where --out holds a run and --resume is not given);
        data-parallel under torchrun."""
        world = world or World()
        train_set, val_set = build_datasets(config)
        identity: ObjectIdentity = train_set.identity()
        if config.optimiser.loss == "symmetric" and identity.symmetry["kind"] == "none":
            raise DataError(f"--loss symmetric: {identity.name} has no symmetry in "
                            f"{identity.asset_source}; use --loss geodesic")
        batch_size = config.optimiser.batch_size
        sampler = GlobalBatchSampler(len(train_set), batch_size, config.seed, world)
        if len(sampler) == 0:
            raise DataError(f"--batch-size {batch_size}: larger than the "
                            f"{len(train_set)} training segments")
        # one loader for the run: its worker processes (spawned) persist across epochs
        train_loader = loader(train_set, sampler, config.runtime.workers)
        torch.manual_seed(config.seed)
        device = resolve_device(config.runtime.device, world)
        model = config.model.build().to(device)
        optimizer = torch.optim.Adam(model.parameters(), lr=config.optimiser.lr)
        run = cls(config, world, train_set, val_set, identity, sampler, train_loader, device,
                  model, model, optimizer, RotationLoss(config.optimiser.loss, identity.symmetry))
        if config.runtime.resume:
            run.restore()
        elif (run.out / "last.pt").exists():
            raise RunFolderError(f"--out {run.out}: already holds a run (last.pt); pass --resume "
                                 "to continue it or choose another folder")
        run.model, run.net = data_parallel(model, device, world)
        return run

    @property
    def out(self) -> Path:
        return Path(self.config.runtime.out)

    def restore(self) -> None:
        """The network, optimiser state and history of the run's last.pt; CheckpointError
        where that run was started with other settings."""
        ckpt = load_checkpoint(self.out / "last.pt")
        changed = self.config.changed_since(ckpt["config"])
        if changed:
            raise CheckpointError(f"--resume {self.out / 'last.pt'}: the run was started with "
                                  f"other settings ({', '.join(changed)})")
        self.model.load_state_dict(ckpt["model"])
        self.optimizer.load_state_dict(ckpt["optimizer"])  # moved to the parameters' device
        self.history, self.best = list(ckpt["history"]), float(ckpt["best"])

    def payload(self) -> dict:
        return {"config": self.config.to_dict(), "config_hash": self.config.hash(),
                "recipe": self.config.optimiser.recipe, "arch": self.config.model.arch,
                "object": self.identity.to_checkpoint(), "model": self.model.state_dict(),
                "optimizer": self.optimizer.state_dict(), "history": self.history,
                "best": self.best, "epoch": len(self.history)}

    def train_epoch(self, epoch: int) -> tuple[float, int, float]:
        """Mean training loss (degrees), samples seen by all ranks, and samples per second of
        one epoch."""
        c = self.config.optimiser
        self.sampler.set_epoch(epoch)
        self.net.train()
        total, count, start = 0.0, 0, time.perf_counter()
        step = epoch * len(self.sampler)
        bar = tqdm(self.train_loader, total=len(self.sampler),
                   desc=f"epoch {epoch + 1}/{c.epochs}", disable=not self.world.is_main,
                   unit="batch", leave=False)
        for points, labels, _ in bar:
            points, labels = points.to(self.device), labels.to(self.device)
            angles = self.loss(self.model.to_rotmat(self.net(points)), rotvec_to_rotmat(labels))
            loss = angles.mean()
            if not torch.isfinite(loss):  # stop before a NaN reaches the weights and last.pt
                raise TrainingDiverged(f"training diverged in epoch {epoch + 1} (loss "
                                       f"{loss.item()}); the checkpoints hold the last good "
                                       "epoch: lower --lr or use --recipe stable")
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if c.clip_grad > 0:
                torch.nn.utils.clip_grad_norm_(self.model.parameters(), c.clip_grad)
            for group in self.optimizer.param_groups:
                group["lr"] = learning_rate(c, step, len(self.sampler))
            self.optimizer.step()
            step += 1
            total, count = total + float(angles.detach().sum()), count + len(labels)
            rate = count * self.world.size / (time.perf_counter() - start)
            bar.set_postfix(loss=f"{math.degrees(total / count):.2f}deg", rate=f"{rate:.0f}/s")
        total, count = sum_over_ranks([total, count], self.world)
        return math.degrees(total / count), int(count), count / (time.perf_counter() - start)

    def fit(self) -> list[dict]:
        c = self.config.optimiser
        main = self.world.is_main
        if main:
            self.out.mkdir(parents=True, exist_ok=True)
            self._write_csv()
        writer = _summary_writer(self.out / "tb") if main else None
        epochs = tqdm(range(len(self.history), c.epochs),
                      desc=f"{self.config.model.arch} {self.identity.name}", disable=not main,
                      unit="epoch", initial=len(self.history), total=c.epochs)
        for epoch in epochs:
            start = time.perf_counter()
            train_loss, samples, rate = self.train_epoch(epoch)
            val_geo, val_sym = (validation_error_deg(self.model, self.val_set, c.batch_size,
                                                     self.world)
                                if self.val_set is not None else (math.nan, math.nan))
            row = {"epoch": epoch + 1, "samples": samples, "train_loss_deg": train_loss,
                   "val_error_deg": val_geo, "val_sym_error_deg": val_sym, "samples_per_s": rate,
                   "seconds": time.perf_counter() - start}
            self.history.append(row)
            score = val_sym if c.loss == "symmetric" else val_geo
            score = train_loss if math.isnan(score) else score
            improved = score < self.best
            self.best = min(self.best, score)
            epochs.set_postfix(loss=f"{train_loss:.2f}", val=f"{val_geo:.2f}deg",
                               rate=f"{rate:.0f}/s")
            if main:
                self._save(row, improved, writer)
        if writer is not None:
            writer.close()
        return self.history

    def _save(self, row: dict, improved: bool, writer) -> None:
        """An epoch's checkpoints (last.pt; best.pt when ``improved``), CSV and TensorBoard."""
        save_checkpoint(self.out / "last.pt", self.payload())
        if improved:
            save_checkpoint(self.out / "best.pt", self.payload())
        self._write_csv()
        for key in CSV_FIELDS[1:]:
            writer.add_scalar(key, row[key], row["epoch"])
        writer.flush()

    def _write_csv(self) -> None:
        """metrics.csv from the history (rewritten, so a resumed run has no stale rows)."""
        tmp = self.out / ".metrics.csv.tmp"
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, CSV_FIELDS)
            w.writeheader()
            w.writerows(self.history)
        tmp.replace(self.out / "metrics.csv")


def data_parallel(model: RotationNet, device: torch.device, world: World
                  ) -> tuple[RotationNet, nn.Module]:
    """(model, net): under torchrun its batch norm synchronised over the ranks and ``net``
    its DistributedDataParallel wrapper; in one process the model twice."""
    if world.size == 1:
        return model, model
    if device.type == "cuda":
        model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)
    else:
        convert_sync_batchnorm(model)
    return model, torch.nn.parallel.DistributedDataParallel(
        model, device_ids=[device] if device.type == "cuda" else None)


def resolve_device(name: str, world: World) -> torch.device:
    """``auto``: the GPU when there is one (this rank's, under torchrun), else the CPU."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        build = "with" if torch.version.cuda else "without"
        raise DeviceError(f"--device cuda: no CUDA device is available (torch "
                          f"{torch.__version__}, built {build} CUDA)")
    check_choice("--device", name, Device, ConfigError)
    if name == "cuda":
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return torch.device("cpu")


def _summary_writer(path: Path):
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(str(path))
