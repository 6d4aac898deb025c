"""Training loop of learn-train: Adam on the geodesic (or symmetry-aware) loss, checkpoints
every epoch (``last.pt``) and at the best validation error (``best.pt``), exact resume, CSV and
TensorBoard logs, data-parallel under torchrun.

A run folder holds ``last.pt``, ``best.pt``, ``metrics.csv`` (one row per epoch) and ``tb/``.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Literal, get_args

import torch
from tqdm import tqdm

from learn.checkpoint import CheckpointError, ObjectIdentity, load_checkpoint, save_checkpoint
from learn.data import (
    Augment,
    ConcatSegments,
    DataError,
    SegmentDataset,
    SegmentOptions,
    ShardSegments,
    YCBVSegments,
    read_manifest,
    split_by_group,
)
from learn.distributed import GlobalBatchSampler, World, convert_sync_batchnorm, sum_over_ranks
from learn.models import RotationNet, build_model
from learn.precision import Precision
from learn.rotations import geodesic_distance, rotvec_to_rotmat, symmetric_geodesic_distance
from sim.core.errors import ConfigError

#: Fields that may differ between a run and its resumption (left out of the config hash).
RESUMABLE = ("epochs", "workers", "resume", "device", "out")
#: Settings added after runs were made, with the value those runs had (out of their hash).
LATER_DEFAULTS = {"more_data": [], "pool": "max", "precision": "fp32", "dgcnn": "pytorch"}

Arch = Literal["pn", "dg"]
RotationOutput = Literal["axis_angle", "6d"]
LossKind = Literal["geodesic", "symmetric"]
Pool = Literal["max", "max+avg"]
#: which of WangYueFt/dgcnn's models DG's layers follow (learn/models.py, DGCNN_VARIANTS)
DGCNNVariant = Literal["pytorch", "tensorflow"]
Translation = Literal["gt", "centroid"]
Schedule = Literal["constant", "cosine"]
Recipe = Literal["stable", "paper"]
Device = Literal["auto", "cpu", "cuda"]

#: What each recipe sets (a flag given on the command line overrides it). ``paper``: the
#: paper's Adam at lr 0.008, batch 128, constant rate, axis-angle output. ``stable``: the
#: default, chosen by the comparison in docs/learning.md: warm-up, cosine decay, clipping.
RECIPES: dict[str, dict] = {
    "paper": dict(lr=0.008, batch_size=128, schedule="constant", warmup_epochs=0.0,
                  clip_grad=0.0, rotation_output="axis_angle"),
    "stable": dict(lr=0.002, batch_size=128, schedule="cosine", warmup_epochs=2.0,
                   clip_grad=1.0, rotation_output="6d"),
}


class TrainingDiverged(RuntimeError):
    """The loss became NaN or infinite: the checkpoints hold the last good epoch."""


class DeviceError(RuntimeError):
    """The device asked for is not available."""


class RunFolderError(RuntimeError):
    """--out already holds a run that --resume was not asked to continue."""


def _choice(flag: str, value: str, literal) -> None:
    allowed = get_args(literal)
    if value not in allowed:
        raise ConfigError(f"{flag}: expected {' or '.join(allowed)}, got {value!r}")


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run depends on (stored in its checkpoints, with its hash). Validated
    here, in one place: a bad value raises ConfigError naming the flag. The defaults are
    the ``stable`` recipe's; build from a recipe with ``TrainConfig.for_recipe``."""

    object: str
    out: str
    data: str | None = None
    more_data: tuple[str, ...] = ()  # more sim-generate datasets of the object, mixed in
    ycbv: str | None = None
    bop: str | None = None
    split: str = "train"
    with_syn: bool = False
    arch: Arch = "pn"
    recipe: Recipe = "stable"
    epochs: int = 50
    batch_size: int = RECIPES["stable"]["batch_size"]
    lr: float = RECIPES["stable"]["lr"]
    schedule: Schedule = RECIPES["stable"]["schedule"]
    warmup_epochs: float = RECIPES["stable"]["warmup_epochs"]
    clip_grad: float = RECIPES["stable"]["clip_grad"]  # max gradient norm; 0 = no clipping
    points: int = 256
    k: int = 10
    pool: Pool = "max"  # DG's global pooling: max (the paper's) or max+avg (WangYueFt/dgcnn)
    dgcnn: DGCNNVariant = "pytorch"  # DG's widths and activation (WangYueFt/dgcnn's two models)
    precision: Precision = "fp32"  # of the per-point products (learn/precision.py)
    width: float = 1.0
    rotation_output: RotationOutput = RECIPES["stable"]["rotation_output"]
    loss: LossKind = "geodesic"
    translation: Translation = "gt"
    min_points: int = 32
    occlusion: tuple[float, float] = (0.0, 1.0)
    mask_px: int = 0
    bleed: float = 0.0
    centroid_sigma: float = 0.0
    val_fraction: float = 0.1
    limit: int | None = None
    seed: int = 0
    workers: int = 1
    resume: bool = False
    device: Device = "auto"  # auto (cuda when available), cpu, cuda

    def __post_init__(self):
        object.__setattr__(self, "occlusion", tuple(float(x) for x in self.occlusion))
        object.__setattr__(self, "more_data", tuple(self.more_data))
        if self.pool != "max" and self.arch != "dg":
            raise ConfigError(f"--pool {self.pool}: for --arch dg only (PN pools by max)")
        if self.dgcnn != "pytorch" and self.arch != "dg":
            raise ConfigError(f"--dgcnn {self.dgcnn}: for --arch dg only")
        if self.more_data and self.data is None:
            raise ConfigError("--more-data: goes with --data (sim-generate datasets only)")
        for flag, value, literal in (("--arch", self.arch, Arch),
                                     ("--recipe", self.recipe, Recipe),
                                     ("--schedule", self.schedule, Schedule),
                                     ("--rotation-output", self.rotation_output, RotationOutput),
                                     ("--loss", self.loss, LossKind),
                                     ("--pool", self.pool, Pool),
                                     ("--dgcnn", self.dgcnn, DGCNNVariant),
                                     ("--precision", self.precision, Precision),
                                     ("--translation", self.translation, Translation),
                                     ("--device", self.device, Device)):
            _choice(flag, value, literal)
        for name in ("epochs", "batch_size", "points", "k", "min_points"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')}: expected >= 1, got "
                                  f"{getattr(self, name)}")
        for name in ("warmup_epochs", "clip_grad", "mask_px", "bleed", "centroid_sigma",
                     "workers"):
            if getattr(self, name) < 0:
                raise ConfigError(f"--{name.replace('_', '-')}: expected >= 0, got "
                                  f"{getattr(self, name)}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ConfigError(f"--lr: expected a positive number, got {self.lr}")
        if self.width <= 0:
            raise ConfigError(f"--width: expected > 0, got {self.width}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise ConfigError(f"--val-fraction: expected 0 <= F < 1, got {self.val_fraction}")
        if self.limit is not None and self.limit < 1:
            raise ConfigError(f"--limit: expected >= 1, got {self.limit}")
        lo, hi = self.occlusion
        if not 0.0 <= lo <= hi <= 1.0:
            raise ConfigError(f"--occlusion: expected 0 <= LO <= HI <= 1, got {lo}:{hi}")

    @classmethod
    def for_recipe(cls, recipe: str = "stable", **options) -> TrainConfig:
        """The recipe's settings, overridden by the options given (None = not given)."""
        _choice("--recipe", recipe, Recipe)
        given = {k: v for k, v in options.items() if v is not None}
        return cls(**{**RECIPES[recipe], **given, "recipe": recipe})

    @property
    def options(self) -> SegmentOptions:
        return SegmentOptions(points=self.points, translation=self.translation,
                              min_points=self.min_points, occlusion=self.occlusion,
                              seed=self.seed)

    @property
    def augment(self) -> Augment:
        return Augment(self.mask_px, self.bleed, self.centroid_sigma)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["occlusion"] = list(self.occlusion)
        d["more_data"] = list(self.more_data)
        return d

    def hash(self) -> str:
        """16 hex digits of sha256 over the settings that decide the trained network (all
        but RESUMABLE; the settings added later only where they differ from their
        LATER_DEFAULTS, so that runs made before them keep their hash)."""
        d = {k: v for k, v in self.to_dict().items() if k not in RESUMABLE}
        for key, default in LATER_DEFAULTS.items():
            if d[key] == default:
                d.pop(key)
        blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        """From a checkpoint's config; settings newer than the checkpoint take the values
        that reproduce what trained it (the paper's constant rate, no clipping)."""
        names = {f.name for f in fields(cls)}
        if "recipe" not in d:  # checkpoints from before recipes existed
            d = {**RECIPES["paper"], **d, "recipe": "paper"}
        return cls(**{k: v for k, v in d.items() if k in names})


def learning_rate(config: TrainConfig, step: int, steps_per_epoch: int) -> float:
    """The rate at optimizer step ``step`` (0-based): linear warm-up from lr / warm-up steps
    to lr over ``warmup_epochs``, then constant or a cosine decay to 0 at the last step."""
    warmup = round(config.warmup_epochs * steps_per_epoch)
    if step < warmup:
        return config.lr * (step + 1) / warmup
    if config.schedule == "constant":
        return config.lr
    if config.schedule == "cosine":
        total = max(config.epochs * steps_per_epoch - warmup, 1)
        return config.lr * 0.5 * (1 + math.cos(math.pi * min(step - warmup, total) / total))
    raise AssertionError(config.schedule)


def build_datasets(config: TrainConfig) -> tuple[SegmentDataset, SegmentDataset | None]:
    """Train and validation sets, split by shard (``--data``), by sequence (``--ycbv``) or by
    scene (``--bop``)."""
    if [config.data, config.ycbv, config.bop].count(None) != 2:
        raise ConfigError("give exactly one of --data DIR, --ycbv ROOT and --bop ROOT")
    if config.bop is not None:
        from learn.bop_data import bop_datasets

        return bop_datasets(config)
    if config.data is not None:
        roots = [config.data, *config.more_data]
        splits = [split_by_group(list(range(len(read_manifest(r)["shards"]))),
                                 config.val_fraction, config.seed) for r in roots]
        train_ids, val_ids = ([s[i] for s in splits] for i in (0, 1))

        def make(ids, augment: Augment) -> SegmentDataset:
            parts = [ShardSegments(r, config.object, config.options, augment, i)
                     for r, i in zip(roots, ids) if i or len(roots) == 1]
            return parts[0] if len(parts) == 1 else ConcatSegments(parts)
        val_ids = val_ids if any(val_ids) else []
    else:
        from sim.formats.ycbv_reader import YCBVideo

        data = YCBVideo(config.ycbv)
        frames = data.frame_list(config.split)
        sequences = sorted({f.split("/")[0] for f in frames})
        train_seq, val_seq = split_by_group(sequences, config.val_fraction, config.seed)
        syn = data.frame_list("data_syn") if config.with_syn else []
        train_ids = [f for f in frames if f.split("/")[0] in train_seq] + syn
        val_ids = [f for f in frames if f.split("/")[0] in val_seq]

        def make(ids, augment: Augment) -> SegmentDataset:
            return YCBVSegments(config.ycbv, config.object, ids, config.options, augment)
    train_set = make(train_ids, config.augment)  # augmentations for training only
    train_set.limit(config.limit)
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
        if kind not in ("geodesic", "symmetric"):
            raise ValueError(f"--loss: expected geodesic or symmetric, got {kind!r}")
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


class Run:
    """One training run in its folder: model, optimizer, history; checkpoints and logs."""

    def __init__(self, config: TrainConfig, world: World | None = None):
        self.config, self.world = config, world or World()
        self.out = Path(config.out)
        self.train_set, self.val_set = build_datasets(config)
        self.identity: ObjectIdentity = self.train_set.identity()
        if config.loss == "symmetric" and self.identity.symmetry["kind"] == "none":
            raise DataError(f"--loss symmetric: {self.identity.name} has no symmetry in "
                            f"{self.identity.asset_source}; use --loss geodesic")
        self.sampler = GlobalBatchSampler(len(self.train_set), config.batch_size, config.seed,
                                          self.world)
        if len(self.sampler) == 0:
            raise DataError(f"--batch-size {config.batch_size}: larger than the "
                            f"{len(self.train_set)} training segments")
        # one loader for the run: its worker processes (spawned) persist across epochs
        self.train_loader = loader(self.train_set, self.sampler, config.workers)
        torch.manual_seed(config.seed)
        self.device = resolve_device(config.device, self.world)
        self.model = build_model(config.arch, 3, config.rotation_output, config.width,
                                 config.k, pool=config.pool, dgcnn=config.dgcnn
                                 ).to(self.device)
        self.model.set_precision(config.precision)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=config.lr)
        self.loss = RotationLoss(config.loss, self.identity.symmetry)
        self.history: list[dict] = []
        self.best = math.inf
        if config.resume:
            self._restore()
        elif (self.out / "last.pt").exists():
            raise RunFolderError(f"--out {self.out}: already holds a run (last.pt); pass --resume "
                            "to continue it or choose another folder")
        self.net = self.model
        if self.world.size > 1:
            if self.device.type == "cuda":
                self.model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(self.model)
            else:
                convert_sync_batchnorm(self.model)
            self.net = torch.nn.parallel.DistributedDataParallel(
                self.model, device_ids=[self.device] if self.device.type == "cuda" else None)

    def _restore(self) -> None:
        ckpt = load_checkpoint(self.out / "last.pt")
        saved = {**LATER_DEFAULTS, **ckpt["config"]}  # runs from before a setting existed
        saved = {k: v for k, v in saved.items() if k not in RESUMABLE}
        now = {k: v for k, v in self.config.to_dict().items() if k not in RESUMABLE}
        changed = sorted(k for k in now if saved.get(k) != now[k])
        if changed:
            raise CheckpointError(f"--resume {self.out / 'last.pt'}: the run was started with "
                                  f"other settings ({', '.join(changed)})")
        self.model.load_state_dict(ckpt["model"])
        self.optimizer.load_state_dict(ckpt["optimizer"])  # moved to the parameters' device
        self.history, self.best = list(ckpt["history"]), float(ckpt["best"])

    def payload(self) -> dict:
        return {"config": self.config.to_dict(), "config_hash": self.config.hash(),
                "recipe": self.config.recipe, "arch": self.config.arch,
                "object": self.identity.to_checkpoint(), "model": self.model.state_dict(),
                "optimizer": self.optimizer.state_dict(), "history": self.history,
                "best": self.best, "epoch": len(self.history)}

    def train_epoch(self, epoch: int) -> tuple[float, int, float]:
        """Mean training loss (degrees), samples seen by all ranks, and samples per second of
        one epoch."""
        c = self.config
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
        c = self.config
        main = self.world.is_main
        if main:
            self.out.mkdir(parents=True, exist_ok=True)
            self._write_csv()
        writer = _summary_writer(self.out / "tb") if main else None
        epochs = tqdm(range(len(self.history), c.epochs), desc=f"{c.arch} {self.identity.name}",
                      disable=not main, unit="epoch", initial=len(self.history), total=c.epochs)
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
                save_checkpoint(self.out / "last.pt", self.payload())
                if improved:
                    save_checkpoint(self.out / "best.pt", self.payload())
                self._write_csv()
                for key in CSV_FIELDS[1:]:
                    writer.add_scalar(key, row[key], epoch + 1)
                writer.flush()
        if writer is not None:
            writer.close()
        return self.history

    def _write_csv(self) -> None:
        """metrics.csv from the history (rewritten, so a resumed run has no stale rows)."""
        tmp = self.out / ".metrics.csv.tmp"
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, CSV_FIELDS)
            w.writeheader()
            w.writerows(self.history)
        tmp.replace(self.out / "metrics.csv")


def resolve_device(name: str, world: World) -> torch.device:
    """``auto``: the GPU when there is one (this rank's, under torchrun), else the CPU."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        build = "with" if torch.version.cuda else "without"
        raise DeviceError(f"--device cuda: no CUDA device is available (torch "
                          f"{torch.__version__}, built {build} CUDA)")
    _choice("--device", name, Device)
    if name == "cuda":
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return torch.device("cpu")


def _summary_writer(path: Path):
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(str(path))
