"""What a training run depends on (learn-train's flags), in frozen, validated groups, and the
hash a checkpoint records of it.

``TrainConfig`` holds one group per concern, each validated where it is made (a bad value
raises ConfigError naming its flag), and the run's ``seed`` (the split, the point sampling,
the initial weights and the batch order):

- ``data`` (DataConfig): which segments of which object are read, and how: the source
  (``--data`` with ``--more-data``, ``--ycbv`` with ``--split`` and ``--with-syn``, or ``--bop``
  with ``--split``), the points sampled per segment, the translation removed (metres), which
  segments are used (``--min-points``, the occlusion range O in [0, 1], ``--limit``) and the
  share held out for validation;
- ``model`` (ModelConfig): the network and its products' precision; ``ModelConfig.build`` makes
  it, for training (learn/train.py) and for prediction (learn/predict.py) alike;
- ``optimiser`` (OptimiserConfig): the recipe and what it sets (Adam's peak rate, batch, rate
  schedule, warm-up in epochs, gradient clipping), the epochs and the loss;
- ``augment`` (AugmentConfig): the training augmentations (mask pixels, bleed fraction,
  centroid error in metres), all off by default;
- ``runtime`` (RuntimeConfig): where and how this process runs (the run folder, DataLoader
  workers, resume, device); these may change when a run is resumed.

Checkpoints and weights files store the flat dict of the 36 settings by their flag names
(``to_dict``; ``from_dict`` reads it back, from files of every version) and its ``hash``, which
is computed from that flat dict exactly as before the groups existed.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, fields
from typing import Literal

from learn.data import SegmentOptions
from learn.models import RotationNet, build_model
from learn.precision import Precision
from learn.segments import Augment, Translation
from sim.core.errors import ConfigError
from sim.core.flags import check_choice

Arch = Literal["pn", "dg"]
RotationOutput = Literal["axis_angle", "6d"]
LossKind = Literal["geodesic", "symmetric"]
Pool = Literal["max", "max+avg"]
#: which of WangYueFt/dgcnn's models DG's layers follow (learn/models.py, DGCNN_VARIANTS)
DGCNNVariant = Literal["pytorch", "tensorflow"]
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
STABLE = RECIPES["stable"]


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _check_choices(group, **literals) -> None:
    """ConfigError naming the flag unless each named field is one of its Literal's values."""
    for name, literal in literals.items():
        check_choice(_flag(name), getattr(group, name), literal, ConfigError)


def _check_at_least(group, low: int, *names: str) -> None:
    for name in names:
        if getattr(group, name) < low:
            raise ConfigError(f"{_flag(name)}: expected >= {low}, got {getattr(group, name)}")


@dataclass(frozen=True)
class DataConfig:
    """The segments a run reads: of ``object``, from one source, ``points`` sampled per
    segment with ``translation`` removed; those of at least ``min_points`` points and
    occlusion in ``occlusion`` (lo, hi), at most ``limit`` for training; ``val_fraction`` of
    the shards, sequences or scenes held out for validation."""

    object: str
    data: str | None = None
    more_data: tuple[str, ...] = ()  # more sim-generate datasets of the object, mixed in
    ycbv: str | None = None
    bop: str | None = None
    split: str = "train"
    with_syn: bool = False
    points: int = 256
    translation: Translation = "gt"
    min_points: int = 32
    occlusion: tuple[float, float] = (0.0, 1.0)
    val_fraction: float = 0.1
    limit: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "occlusion", tuple(float(x) for x in self.occlusion))
        object.__setattr__(self, "more_data", tuple(self.more_data))
        if self.more_data and self.data is None:
            raise ConfigError("--more-data: goes with --data (sim-generate datasets only)")
        _check_choices(self, translation=Translation)
        _check_at_least(self, 1, "points", "min_points")
        if not 0.0 <= self.val_fraction < 1.0:
            raise ConfigError(f"--val-fraction: expected 0 <= F < 1, got {self.val_fraction}")
        if self.limit is not None and self.limit < 1:
            raise ConfigError(f"--limit: expected >= 1, got {self.limit}")
        lo, hi = self.occlusion
        if not 0.0 <= lo <= hi <= 1.0:
            raise ConfigError(f"--occlusion: expected 0 <= LO <= HI <= 1, got {lo}:{hi}")


@dataclass(frozen=True)
class ModelConfig:
    """The network: PN or DG (``k`` neighbours; ``pool`` and ``dgcnn`` for DG only), its
    channel multiplier ``width``, its output (axis-angle or 6D) and the precision of its
    per-point products (learn/precision.py)."""

    arch: Arch = "pn"
    k: int = 10
    pool: Pool = "max"  # DG's global pooling: max (the paper's) or max+avg (WangYueFt/dgcnn)
    dgcnn: DGCNNVariant = "pytorch"  # DG's widths and activation (WangYueFt/dgcnn's two models)
    precision: Precision = "fp32"
    width: float = 1.0
    rotation_output: RotationOutput = STABLE["rotation_output"]

    def __post_init__(self):
        if self.pool != "max" and self.arch != "dg":
            raise ConfigError(f"--pool {self.pool}: for --arch dg only (PN pools by max)")
        if self.dgcnn != "pytorch" and self.arch != "dg":
            raise ConfigError(f"--dgcnn {self.dgcnn}: for --arch dg only")
        _check_choices(self, arch=Arch, rotation_output=RotationOutput, pool=Pool,
                       dgcnn=DGCNNVariant, precision=Precision)
        _check_at_least(self, 1, "k")
        if self.width <= 0:
            raise ConfigError(f"--width: expected > 0, got {self.width}")

    def build(self) -> RotationNet:
        """The network, untrained (its initial weights drawn from torch's generator), on the
        CPU, in the fused form, its products in ``precision``; input (B, N, 3)."""
        return build_model(self.arch, 3, self.rotation_output, self.width, self.k,
                           pool=self.pool, dgcnn=self.dgcnn).set_precision(self.precision)


@dataclass(frozen=True)
class OptimiserConfig:
    """How the network is fitted: the ``recipe`` and what it sets (peak rate ``lr`` of Adam,
    global ``batch_size``, ``schedule`` after a linear warm-up of ``warmup_epochs``, the
    largest gradient norm ``clip_grad``, 0 = none), the ``epochs`` and the ``loss``. The
    defaults are the ``stable`` recipe's."""

    recipe: Recipe = "stable"
    epochs: int = 50
    batch_size: int = STABLE["batch_size"]
    lr: float = STABLE["lr"]
    schedule: Schedule = STABLE["schedule"]
    warmup_epochs: float = STABLE["warmup_epochs"]
    clip_grad: float = STABLE["clip_grad"]
    loss: LossKind = "geodesic"

    def __post_init__(self):
        _check_choices(self, recipe=Recipe, schedule=Schedule, loss=LossKind)
        _check_at_least(self, 1, "epochs", "batch_size")
        _check_at_least(self, 0, "warmup_epochs", "clip_grad")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ConfigError(f"--lr: expected a positive number, got {self.lr}")


@dataclass(frozen=True)
class AugmentConfig:
    """The training augmentations (learn/segments.py ``Augment``): masks eroded or dilated by up
    to ``mask_px`` pixels, ``bleed`` of the points from around the mask, a translation error
    of ``centroid_sigma`` metres."""

    mask_px: int = 0
    bleed: float = 0.0
    centroid_sigma: float = 0.0

    def __post_init__(self):
        _check_at_least(self, 0, "mask_px", "bleed", "centroid_sigma")

    def build(self) -> Augment:
        return Augment(self.mask_px, self.bleed, self.centroid_sigma)


@dataclass(frozen=True)
class RuntimeConfig:
    """Where and how this process runs: the run folder ``out``, ``workers`` DataLoader
    processes per rank, ``resume`` the run in ``out``, the ``device`` (auto: cuda when
    available)."""

    out: str
    workers: int = 1
    resume: bool = False
    device: Device = "auto"

    def __post_init__(self):
        _check_choices(self, device=Device)
        _check_at_least(self, 0, "workers")


GROUPS = {"data": DataConfig, "model": ModelConfig, "optimiser": OptimiserConfig,
          "augment": AugmentConfig, "runtime": RuntimeConfig}
#: each group's settings, by flag name; with ``seed``, the 36 of the flat dict
FIELDS = {group: frozenset(f.name for f in fields(kind)) for group, kind in GROUPS.items()}
SETTINGS = frozenset().union(*FIELDS.values(), {"seed"})

# The hash's business: which flat settings it leaves out, and those it leaves out at the value
# they had before they existed.
#: Settings that may differ between a run and its resumption (left out of the config hash).
RESUMABLE = ("epochs", "workers", "resume", "device", "out")
#: Settings added after runs were made, with the value those runs had (out of their hash).
LATER_DEFAULTS = {"more_data": [], "pool": "max", "precision": "fp32", "dgcnn": "pytorch"}


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run depends on (stored in its checkpoints, flat, with its hash), by group
    (module docstring). Make one from flag-named settings with ``TrainConfig.of`` or, the
    recipe's settings first, ``TrainConfig.for_recipe``."""

    data: DataConfig
    runtime: RuntimeConfig
    model: ModelConfig = field(default_factory=ModelConfig)
    optimiser: OptimiserConfig = field(default_factory=OptimiserConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    seed: int = 0

    @classmethod
    def of(cls, **settings) -> TrainConfig:
        """From flat settings named as the flags are (``object``, ``out``, ``lr``, ...), each
        group's defaults for the others; TypeError for a name that is none of them."""
        unknown = set(settings) - SETTINGS
        if unknown:
            raise TypeError(f"TrainConfig: no setting {', '.join(sorted(unknown))}")
        groups = {group: GROUPS[group](**{k: v for k, v in settings.items() if k in own})
                  for group, own in FIELDS.items()}
        return cls(**groups, **({"seed": settings["seed"]} if "seed" in settings else {}))

    @classmethod
    def for_recipe(cls, recipe: str = "stable", **options) -> TrainConfig:
        """The recipe's settings, overridden by the options given (None = not given)."""
        check_choice("--recipe", recipe, Recipe, ConfigError)
        given = {k: v for k, v in options.items() if v is not None}
        return cls.of(**{**RECIPES[recipe], **given, "recipe": recipe})

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        """From a checkpoint's flat config; settings newer than the checkpoint take the values
        that reproduce what trained it (the paper's constant rate, no clipping)."""
        if "recipe" not in d:  # checkpoints from before recipes existed
            d = {**RECIPES["paper"], **d, "recipe": "paper"}
        return cls.of(**{k: v for k, v in d.items() if k in SETTINGS})

    def to_dict(self) -> dict:
        """The flat settings, by flag name (as checkpoints and weights files store them)."""
        d = {k: v for group in GROUPS for k, v in asdict(getattr(self, group)).items()}
        d["occlusion"] = list(self.data.occlusion)
        d["more_data"] = list(self.data.more_data)
        return {**d, "seed": self.seed}

    def hash(self) -> str:
        """16 hex digits of sha256 over the flat settings that decide the trained network
        (all but RESUMABLE; the settings added later only where they differ from their
        LATER_DEFAULTS, so that runs made before them keep their hash)."""
        d = {k: v for k, v in self.to_dict().items() if k not in RESUMABLE}
        for key, default in LATER_DEFAULTS.items():
            if d[key] == default:
                d.pop(key)
        blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def changed_since(self, saved: dict) -> list[str]:
        """The settings, by flag name, in which a checkpoint's flat config ``saved`` differs
        from this one, RESUMABLE ones aside (a setting it predates: its LATER_DEFAULTS
        value)."""
        saved = {**LATER_DEFAULTS, **saved}
        now = {k: v for k, v in self.to_dict().items() if k not in RESUMABLE}
        return sorted(k for k in now if saved.get(k) != now[k])

    @property
    def options(self) -> SegmentOptions:
        d = self.data
        return SegmentOptions(points=d.points, translation=d.translation,
                              min_points=d.min_points, occlusion=d.occlusion, seed=self.seed)
