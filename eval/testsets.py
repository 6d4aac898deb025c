"""The test sets eval-run scores: the target instances of one object in our shards (or every
level of a sim-sweep, or every part of a rendered benchmark), or in YCB-Video frames with
ground-truth or PoseCNN segmentation and translation (a BOP split's: eval/bop_testset.py).

A case is one target instance: where it is (``ref``: a ShardFrameRef, YCBVFrameRef or
BOPInstanceRef, which also reads the image of the case for overlays), its camera-frame segment
points (cut as for training: learn/segments.py), the translation the network's input is centred
with, its true pose and occlusion factor, and, for YCB-Video with PoseCNN results, PoseCNN's own
poses.

Every target instance is a case, as in the YCB-Video toolbox (every object of a keyframe's
meta): one without segment points (no label pixels, or PoseCNN's labels miss it), without a
translation estimate (PoseCNN missed it) or without a PoseCNN pose is kept, and the methods that
need what is missing score it as a miss. Only frames that do not show the object are skipped.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eval.bop_model import BOPObject
from learn.checkpoint import ObjectIdentity
from learn.data import DataError, dataset_object, read_manifest, ycbv_class_id, ycbv_model
from learn.segments import centroid, stored_points, visible_points
from sim.core.ycbv_classes import YCBV_CLASSES
from sim.dataset.instances import frame_occluders, read_instances
from sim.dataset.shards import frame_K, open_shard
from sim.formats.ycbv_occlusion import occlusion_table
from sim.formats.ycbv_reader import YCBVideo, read_posecnn

#: (H, W, 3) uint8 RGB and its (3, 3) K
Image = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class ShardFrameRef:
    """Frame ``frame`` of the shard file ``shard`` of a sim-generate dataset."""

    shard: Path
    frame: int

    def __str__(self) -> str:
        return f"{self.shard.name}:{self.frame}"

    def image(self) -> Image:
        with open_shard(self.shard) as h5:
            if "rgb" not in h5:
                raise DataError(f"{self.shard}: no rgb stored (needed for overlays)")
            return h5["rgb"][self.frame], frame_K(h5, self.frame)

    def depth(self) -> np.ndarray:
        """(H, W) float32 z-depth in metres, 0 = none (for VSD)."""
        with open_shard(self.shard) as h5:
            if "depth" not in h5:
                raise DataError(f"{self.shard}: no depth stored (VSD needs it)")
            return h5["depth"][self.frame].astype(np.float32) * np.float32(
                h5.attrs["depth_scale"])


@dataclass(frozen=True)
class YCBVFrameRef:
    """Frame ``frame_id`` (``SSSS/FFFFFF``, as YCB-Video's lists name it) of the YCB-Video
    root ``root``."""

    root: Path
    frame_id: str

    def __str__(self) -> str:
        return self.frame_id

    def image(self) -> Image:
        frame = YCBVideo(self.root).read_frame(self.frame_id)
        return frame.color, frame.K

    def depth(self) -> np.ndarray:
        """(H, W) float32 z-depth in metres, 0 = none (for VSD)."""
        return YCBVideo(self.root).read_frame(self.frame_id).depth


@dataclass(frozen=True)
class BOPInstanceRef:
    """Instance ``gt_id`` (its row in scene_gt) of image ``im_id`` of scene ``scene_id`` of the
    split ``split`` of the BOP dataset ``root``."""

    root: Path
    split: str
    scene_id: int
    im_id: int
    gt_id: int

    def __str__(self) -> str:
        return f"{self.scene_id:06d}/{self.im_id:06d}:{self.gt_id}"

    def image(self) -> Image:
        from sim.formats.bop_reader import BOPSplit

        data = BOPSplit(self.root, self.split)
        return data.rgb(self.scene_id, self.im_id), data.camera(self.scene_id, self.im_id)[0]

    def depth(self) -> np.ndarray:
        """(H, W) float32 z-depth in metres, 0 = none (for VSD)."""
        from sim.formats.bop_reader import BOPSplit

        return BOPSplit(self.root, self.split).depth_m(self.scene_id, self.im_id)


CaseRef = ShardFrameRef | YCBVFrameRef | BOPInstanceRef


@dataclass
class Case:
    """ref: where it comes from; points (P, 3) camera frame, metres (P = 0: no segment);
    translation (3,): what is subtracted from the points (the estimate; None: none, e.g.
    PoseCNN missed the object); pose (4, 4): ground truth; group: the sweep level;
    occluder: how a sweep frame reached its level (``none``, ``resting``, ``floating``; ""
    when not recorded); baselines: method name -> (4, 4) pose of another method (PoseCNN) for
    this case, None where that method produced none; K (3, 3) and size (width, height): the
    image's camera; bop_id: (scene_id, im_id, gt_id), the instance in BOP's numbering (of
    ``sim-export --format bop`` for our shards: frame n of the dataset is image n % 1000 of
    scene n // 1000, its instances numbered in the shard's order)."""

    ref: CaseRef
    occlusion: float
    points: np.ndarray
    translation: np.ndarray | None
    pose: np.ndarray
    group: str = ""
    baselines: dict[str, np.ndarray | None] = field(default_factory=dict)
    occluder: str = ""
    K: np.ndarray | None = None
    size: tuple[int, int] | None = None
    bop_id: tuple[int, int, int] | None = None

    @property
    def has_input(self) -> bool:
        """Whether a point-cloud method can run on it: points and a translation."""
        return len(self.points) > 0 and self.translation is not None

    @property
    def frame_id(self) -> str:
        """The ref as samples.csv writes it: ``shard-NNNNN.h5:frame``, YCB-Video's
        ``SSSS/FFFFFF``, BOP's ``scene/im:gt_id``."""
        return str(self.ref)


@dataclass
class TestSet:
    """The cases of one object, the identity of the object frame they are in, the model
    points (for ADD), skipped counts by reason, and the object as BOP's errors see it (None:
    BOP scores cannot be computed)."""

    cases: list[Case]
    identity: ObjectIdentity
    model_points: np.ndarray
    skipped: dict[str, int]
    description: str
    bop_object: BOPObject | None = None

    def image_of(self, case: Case) -> Image:
        """The case's (H, W, 3) uint8 RGB image and its (3, 3) K (for overlays)."""
        return case.ref.image()


#: frames per scene folder of ``sim-export --format bop`` (its default), for BOP's image ids
EXPORT_FRAMES_PER_SCENE = 1000


def shard_test_set(root: str | Path, object_name: str, translation: str = "gt",
                   group: str = "") -> TestSet:
    """Every target instance of ``object_name`` in a sim-generate dataset (ground-truth
    segmentation; translation ``gt`` or ``centroid``), those without points included."""
    if translation not in ("gt", "centroid"):
        raise DataError(f"--translation {translation}: synthetic data has gt or centroid")
    manifest = read_manifest(root)
    asset, asset_source = dataset_object(manifest, object_name)
    cases, first = [], 0  # first: the dataset's number of the shard's first frame
    for shard in sorted(manifest["shards"], key=lambda s: s["name"]):
        path = Path(root) / shard["name"]
        with open_shard(path) as h5:
            t = read_instances(h5)
            occluders = frame_occluders(t)
            size = (int(h5.attrs["width"]), int(h5.attrs["height"]))
            for r in np.flatnonzero((t["class_id"] == asset.class_id) & t["is_target"]):
                frame, pose = int(t["frame"][r]), t["pose"][r].astype(np.float64)
                pts = stored_points(h5["instances/points"], t["points_offsets"], r).astype(
                    np.float64)
                centre = pose[:3, 3] if translation == "gt" else centroid(pts)
                n = first + frame
                gt_id = int(np.count_nonzero(t["frame"][:r] == frame))
                cases.append(Case(ShardFrameRef(path, frame), float(t["occlusion"][r]), pts,
                                  centre, pose, group, occluder=occluders.get(frame, ""),
                                  K=np.asarray(frame_K(h5, frame), float), size=size,
                                  bop_id=(n // EXPORT_FRAMES_PER_SCENE,
                                          n % EXPORT_FRAMES_PER_SCENE, gt_id)))
        first += int(shard["frames"])
    if not cases:
        raise DataError(f"--data {root}: no target instances of {asset.name}")
    return TestSet(cases, ObjectIdentity.of_asset(asset, asset_source), asset.model_points, {},
                   f"synthetic {root}", BOPObject.of_asset(asset))


def dataset_parts(root: str | Path) -> list[tuple[str, Path]] | None:
    """(group, dataset folder) of each dataset of a sim-sweep folder (``sweep.json``, group
    ``O=0.30``) or of a rendered benchmark's object (``bench.json``, sim/bench/render.py;
    group the part's name); None when ``root`` is one dataset."""
    root = Path(root)
    if (root / "sweep.json").exists():
        sweep = json.loads((root / "sweep.json").read_text())
        return [(f"O={float(e['level']):.2f}", root / e["dir"]) for e in sweep["levels"]]
    if (root / "bench.json").exists():
        bench = json.loads((root / "bench.json").read_text())
        return [(p["name"], root / p["dir"]) for p in bench["parts"]]
    return None


def synthetic_test_set(root: str | Path, object_name: str, translation: str = "gt") -> TestSet:
    """A dataset, or every dataset of a sweep or a rendered benchmark's object (each case's
    ``group`` is its level or part)."""
    parts = dataset_parts(root)
    if parts is None:
        read_manifest(root)
        return shard_test_set(root, object_name, translation)
    sets = [shard_test_set(d, object_name, translation, group) for group, d in parts]
    kind = "benchmark" if (Path(root) / "bench.json").exists() else "sweep"
    return TestSet([c for p in sets for c in p.cases], sets[0].identity,
                   sets[0].model_points, {}, f"{kind} {root}", sets[0].bop_object)


def ycbv_test_set(root: str | Path, object_name: str, frame_list: str = "keyframe",
                  segmentation: str = "gt", translation: str = "gt",
                  posecnn_results: str | Path | None = None, progress: bool = True) -> TestSet:
    """YCB-Video frames of a list that show ``object_name``; O by rendering (cached).

    segmentation ``gt`` (the label image) or ``posecnn`` (its labels); translation ``gt``,
    ``posecnn`` or ``centroid`` (of the segment). PoseCNN's results are numbered by keyframe
    line, so with ``posecnn_results`` every frame of the list must be a keyframe; PoseCNN's
    poses with and without ICP then become baseline methods, a missed detection a miss.
    Every frame whose meta lists the object is a case, one without label pixels included."""
    data = YCBVideo(root)
    ids = data.frame_list(frame_list)
    if segmentation not in ("gt", "posecnn"):
        raise DataError(f"--segmentation {segmentation}: expected gt or posecnn")
    if translation not in ("gt", "posecnn", "centroid"):
        raise DataError(f"--translation {translation}: expected gt, posecnn or centroid")
    if (segmentation == "posecnn" or translation == "posecnn") and posecnn_results is None:
        raise DataError("--segmentation/--translation posecnn: give --posecnn-results DIR")
    keyframe_index = ({f: i for i, f in enumerate(data.frame_list("keyframe"))}
                      if posecnn_results is not None else {})
    outside = [f for f in ids if posecnn_results is not None and f not in keyframe_index]
    if outside:
        raise DataError(f"--posecnn-results: PoseCNN's results cover keyframe.txt only; "
                        f"{len(outside)} frames of --list {frame_list} are not keyframes "
                        f"(first: {outside[0]})")
    cid = ycbv_class_id(object_name)
    data.check_frames(ids)
    shown, absent = data.frames_with(ids, cid)
    if not shown:
        raise DataError(f"--ycbv {root}: no frame of the list shows {YCBV_CLASSES[cid]}")
    occ = occlusion_table(data, shown, progress=progress)
    cases = []
    for fid in shown:
        frame = data.read_frame(fid)
        pose = frame.pose_of(cid)
        result = (read_posecnn(posecnn_results, keyframe_index[fid])
                  if posecnn_results is not None else None)
        detected = None if result is None else result.pose_of(cid)
        labels = result.labels if segmentation == "posecnn" else frame.label
        pts = visible_points(labels == cid, frame.depth, frame.K)
        if translation == "gt":
            t = pose[:3, 3]
        elif translation == "centroid":
            t = centroid(pts)
        else:
            t = None if detected is None else detected[:3, 3]
        occlusion = next(r["occlusion"] for r in occ[fid] if r["class_id"] == cid)
        baselines = ({} if result is None else
                     {"PoseCNN": detected, "PoseCNN+ICP": result.pose_of(cid, icp=True)})
        scene, image = fid.split("/")
        cases.append(Case(YCBVFrameRef(data.root, fid), occlusion, pts.astype(np.float64),
                          None if t is None else np.asarray(t, float), pose,
                          baselines=baselines, K=np.asarray(frame.K, float),
                          size=(frame.depth.shape[1], frame.depth.shape[0]),
                          bop_id=(int(scene), int(image), 0)))
    asset, asset_source = ycbv_model(data, cid)
    return TestSet(cases, ObjectIdentity.of_asset(asset, asset_source), asset.model_points,
                   {"target absent": absent},
                   f"YCB-Video {root} ({frame_list}, segmentation {segmentation}, "
                   f"translation {translation})", BOPObject.of_asset(asset))
