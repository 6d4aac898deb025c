"""The generator's configuration: one dataclass, built from defaults, a config file and flags.

The config hash identifies the data a run produces: it leaves out what does not change the
data (``frames``, ``workers``, ``backend``, ``ray_address``, ``out``, ``compression``: the image
codec changes the files, not the decoded data; ``scenes``: a replay makes the data of the
config its scene file records), so a run can be extended or resumed with other
settings of those (docs/design.md).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Literal

from sim.annotate.depth_models import DepthNoiseName
from sim.control.request import OccluderMode
from sim.core.bins import OcclusionVariant
from sim.core.camera import CAMERA_SETS, Intrinsics, camera_choices
from sim.core.errors import ConfigError
from sim.core.flags import check_choice, parse_pair
from sim.dataset.shards import ImageCodec
from sim.scene.upright import Placement

MODALITIES = ("rgb", "depth", "instance", "points", "amodal")
DEFAULT_MODALITIES = ("rgb", "depth", "instance", "points")
NOT_HASHED = ("frames", "workers", "backend", "ray_address", "out", "compression", "scenes")
DEFAULT_CAMERA = "ycbv1"
DEFAULT_PLACEMENT = "drop"
OLD_DEPTH_NOISE = {"none": False, "edge-dropout": True}  # depth_noise as data_config records it


Shading = Literal["flat", "realistic"]
Support = Literal["random", "table", "bin"]
Backend = Literal["local", "ray"]


@dataclass(frozen=True)
class GenerateConfig:
    objects: tuple[str, ...] = ("035_power_drill",)
    frames: int = 1000
    out: str = "data/out"
    seed: int = 0
    workers: int = 0  # 0 = all cores
    frames_per_shard: int = 200
    views_per_scene: int = 25
    distractors: tuple[int, int] = (3, 8)
    assets: str | None = None
    modalities: tuple[str, ...] = DEFAULT_MODALITIES
    depth_noise: DepthNoiseName = "none"  # sim/annotate/depth_models.py; true = edge-dropout
    shading: Shading = "flat"
    support: Support = "random"
    placement: Placement = DEFAULT_PLACEMENT  # drop or upright (sim/scene/upright.py)
    max_points: int = 2048
    backend: Backend = "local"
    ray_address: str | None = None
    occlusion: tuple[float, float] | None = None  # every target's O in [LO, HI]
    occlusion_dist: tuple[float, float] | None = None  # O uniform over [LO, HI]
    occlusion_tolerance: float = 0.025  # half width of a uniform level's band
    occlusion_variant: OcclusionVariant = "inframe"
    occluder: OccluderMode = "auto"
    compression: ImageCodec = "gzip"  # image codec (sim/dataset/shards.py)
    camera: str = DEFAULT_CAMERA  # ycbv1, ycbv2, ycbv (each scene one of both) or a file
    scenes: str | None = None  # a scene file to replay (sim/generate/replay.py), not simulate

    def __post_init__(self):
        if isinstance(self.depth_noise, bool):  # configs and manifests before the named models
            object.__setattr__(self, "depth_noise", "edge-dropout" if self.depth_noise else "none")
        if self.assets is not None:  # recorded absolute, so readers find it from anywhere
            object.__setattr__(self, "assets", str(Path(self.assets).resolve()))
        if self.frames < 1:
            raise ConfigError(f"--frames: expected a positive count, got {self.frames}")
        if self.frames_per_shard < 1:
            raise ConfigError("--frames-per-shard: expected a positive count, "
                              f"got {self.frames_per_shard}")
        if self.views_per_scene < 1:
            raise ConfigError("--views-per-scene: expected a positive count, "
                              f"got {self.views_per_scene}")
        lo, hi = self.distractors
        if not 0 <= lo <= hi:
            raise ConfigError(f"--distractors: expected MIN:MAX with 0 <= MIN <= MAX, "
                              f"got {lo}:{hi}")
        bad = [m for m in self.modalities if m not in MODALITIES]
        if bad or not self.modalities:
            raise ConfigError(f"--modalities: expected some of {','.join(MODALITIES)}, "
                              f"got {','.join(self.modalities) or 'nothing'}")
        for flag, value, literal in (("--shading", self.shading, Shading),
                                     ("--support", self.support, Support),
                                     ("--placement", self.placement, Placement),
                                     ("--backend", self.backend, Backend),
                                     ("--occlusion-variant", self.occlusion_variant,
                                      OcclusionVariant),
                                     ("--occluder", self.occluder, OccluderMode),
                                     ("--depth-noise", self.depth_noise, DepthNoiseName),
                                     ("--compression", self.compression, ImageCodec)):
            check_choice(flag, value, literal, ConfigError)
        if not self.objects:
            raise ConfigError("--objects: expected at least one target object")
        for flag, band in (("--occlusion", self.occlusion),
                           ("--occlusion-dist", self.occlusion_dist)):
            if band is not None and not 0.0 <= band[0] <= band[1] <= 1.0:
                raise ConfigError(f"{flag}: expected 0 <= LO <= HI <= 1, got {band[0]}:{band[1]}")
        if self.occlusion is not None and self.occlusion_dist is not None:
            raise ConfigError("--occlusion and --occlusion-dist: give one of them")
        if not 0.0 < self.occlusion_tolerance <= 0.5:
            raise ConfigError("--occlusion-tolerance: expected a value in (0, 0.5], got "
                              f"{self.occlusion_tolerance}")
        camera_choices(self.camera)  # ConfigError naming --camera
        if self.compression == "zstd" and importlib.util.find_spec("hdf5plugin") is None:
            raise ConfigError("--compression zstd: needs the hdf5plugin package (pip install "
                              "'rotsim[zstd]'); gzip and lzf need nothing beyond h5py")

    @property
    def num_shards(self) -> int:
        return -(-self.frames // self.frames_per_shard)

    def shard_frames(self, k: int) -> int:
        """Frames in shard k: [k F, min((k + 1) F, N))."""
        return min(self.frames_per_shard, self.frames - k * self.frames_per_shard)

    def data_config(self) -> dict:
        """The options that decide the data (hashed, stored in every shard)."""
        d = asdict(self)
        for key in NOT_HASHED:
            d.pop(key)
        # the default camera is left out, so that datasets made before --camera keep their
        # hash; a camera file counts by its intrinsics, not its path
        if self.camera == DEFAULT_CAMERA:
            d.pop("camera")
        elif self.camera not in CAMERA_SETS:
            d["camera"] = asdict(camera_choices(self.camera)["file"])
        # so is the default placement, the only one before --placement
        if self.placement == DEFAULT_PLACEMENT:
            d.pop("placement")
        # the two models from before the named ones are recorded as the flag was, false and
        # true, so that their datasets keep their hash
        d["depth_noise"] = OLD_DEPTH_NOISE.get(self.depth_noise, self.depth_noise)
        return d

    def cameras(self) -> dict[str, Intrinsics]:
        """The cameras a scene draws from, by name (``sim/core/camera.py camera_choices``)."""
        return camera_choices(self.camera)

    def hash(self) -> str:
        blob = json.dumps(self.data_config(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def load_config_file(path: str | Path) -> dict:
    """Options from a YAML or JSON file (keys as the flags, with _ for -)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"--config {path}: no such file")
    text = path.read_text()
    try:
        if path.suffix in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text)
        else:
            data = json.loads(text)
    except Exception as exc:
        raise ConfigError(f"--config {path}: cannot parse ({exc.__class__.__name__})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"--config {path}: expected a mapping of option: value")
    known = {f.name for f in fields(GenerateConfig)}
    data = {k.replace("-", "_"): v for k, v in data.items()}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"--config {path}: unknown option(s) {', '.join(unknown)}")
    return data


def build_config(file_options: dict, flag_options: dict) -> GenerateConfig:
    """Defaults, overridden by the file, overridden by the flags given (None = not given)."""
    merged = {**file_options, **{k: v for k, v in flag_options.items() if v is not None}}
    for key in ("objects", "modalities"):
        if isinstance(merged.get(key), str):
            merged[key] = tuple(x for x in merged[key].replace(",", " ").split() if x)
        elif key in merged:
            merged[key] = tuple(merged[key])
    if isinstance(merged.get("occlusion"), str):
        merged["occlusion"] = parse_pair(merged["occlusion"], "--occlusion")
    if isinstance(merged.get("occlusion_dist"), str):
        kind, _, band = merged["occlusion_dist"].partition(":")
        if kind != "uniform":
            raise ConfigError(f"--occlusion-dist: expected uniform:LO:HI, got "
                              f"{merged['occlusion_dist']!r}")
        merged["occlusion_dist"] = parse_pair(band, "--occlusion-dist uniform")
    for key in ("occlusion", "occlusion_dist"):
        if isinstance(merged.get(key), list):
            merged[key] = tuple(float(x) for x in merged[key])
    if isinstance(merged.get("distractors"), str):
        merged["distractors"] = parse_pair(merged["distractors"], "--distractors", int,
                                            "MIN:MAX (two integers)")
    elif "distractors" in merged:
        value = merged["distractors"]
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ConfigError(f"distractors: expected [MIN, MAX] or \"MIN:MAX\" (quoted in "
                              f"YAML), got {value!r}")
        merged["distractors"] = tuple(int(x) for x in value)
    return GenerateConfig(**merged)
