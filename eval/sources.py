"""Test cases for eval: target segments of one object from our shards (or every level of a
sim-sweep), or from YCB-Video frames with ground-truth or PoseCNN segmentation and translation.

A case is one target instance: its camera-frame segment points, the translation the network's
input is centred with, its true pose and occlusion factor; a source also gives the image of a
case (for overlays) and, for YCB-Video with PoseCNN results, PoseCNN's own poses.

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

from learn.checkpoint import ObjectIdentity
from learn.data import DataError, SegmentOptions, ShardSegments, read_manifest
from sim.dataset.instances import frame_occluders, read_instances
from sim.dataset.shards import frame_K, open_shard
from sim.formats.ycbv_occlusion import occlusion_table
from sim.formats.ycbv_reader import YCBVideo, read_posecnn


@dataclass
class Case:
    """frame_id: where it comes from; points (P, 3) camera frame, metres (P = 0: no segment);
    translation (3,): what is subtracted from the points (the estimate; None: none, e.g.
    PoseCNN missed the object); pose (4, 4): ground truth; group: the sweep level;
    occluder: how a sweep frame reached its level (``none``, ``resting``, ``floating``; ""
    when not recorded); baselines: method name -> (4, 4) pose of another method (PoseCNN) for
    this case, None where that method produced none."""

    frame_id: str
    occlusion: float
    points: np.ndarray
    translation: np.ndarray | None
    pose: np.ndarray
    group: str = ""
    baselines: dict[str, np.ndarray | None] = field(default_factory=dict)
    occluder: str = ""

    @property
    def has_input(self) -> bool:
        """Whether a point-cloud method can run on it: points and a translation."""
        return len(self.points) > 0 and self.translation is not None


@dataclass
class TestSet:
    """The cases of one object, the identity of the object frame they are in, the model
    points (for ADD), skipped counts by reason, and how to fetch a case's image."""

    cases: list[Case]
    identity: ObjectIdentity
    model_points: np.ndarray
    skipped: dict[str, int]
    image_of: object  # callable (Case) -> ((H, W, 3) uint8 RGB, (3, 3) K)
    description: str


def shard_test_set(root: str | Path, object_name: str, translation: str = "gt",
                   group: str = "") -> TestSet:
    """Every target instance of ``object_name`` in a sim-generate dataset (ground-truth
    segmentation; translation ``gt`` or ``centroid``), those without points included."""
    if translation not in ("gt", "centroid"):
        raise DataError(f"--translation {translation}: synthetic data has gt or centroid")
    ds = ShardSegments(root, object_name, SegmentOptions(min_points=1))
    stored = {(item.shard, item.frame, item.instance_id): index
              for index, item in enumerate(ds.items)}
    cases = []
    for k, path in enumerate(ds.paths):
        with open_shard(path) as h5:
            t = read_instances(h5)
        occluders = frame_occluders(t)
        for r in np.flatnonzero((t["class_id"] == ds.asset.class_id) & t["is_target"]):
            frame, pose = int(t["frame"][r]), t["pose"][r].astype(np.float64)
            index = stored.get((k, frame, int(t["instance_id"][r])))
            pts = (np.zeros((0, 3)) if index is None
                   else ds.stored_points(index).astype(np.float64))
            centre = pose[:3, 3] if translation == "gt" else (
                pts.mean(axis=0) if len(pts) else None)
            cases.append(Case(f"{path.name}:{frame}", float(t["occlusion"][r]), pts, centre,
                              pose, group, occluder=occluders.get(frame, "")))

    def image_of(case: Case):
        name, frame = case.frame_id.split(":")
        with open_shard(Path(root) / name) as h5:
            if "rgb" not in h5:
                raise DataError(f"{root}/{name}: no rgb stored (needed for overlays)")
            return h5["rgb"][int(frame)], frame_K(h5, int(frame))

    return TestSet(cases, ds.identity(), ds.asset.model_points, {}, image_of,
                   f"synthetic {root}")


def sweep_levels(root: str | Path) -> list[tuple[float, Path]] | None:
    """(level, dataset folder) of a sim-sweep folder, or None when ``root`` is not one."""
    path = Path(root) / "sweep.json"
    if not path.exists():
        return None
    sweep = json.loads(path.read_text())
    return [(float(e["level"]), Path(root) / e["dir"]) for e in sweep["levels"]]


def synthetic_test_set(root: str | Path, object_name: str, translation: str = "gt") -> TestSet:
    """A dataset, or every level of a sweep (each case's ``group`` is its level)."""
    levels = sweep_levels(root)
    if levels is None:
        read_manifest(root)
        return shard_test_set(root, object_name, translation)
    parts = [shard_test_set(d, object_name, translation, f"O={lv:.2f}") for lv, d in levels]
    by_group = {p.cases[0].group: p for p in parts if p.cases}

    def image_of(case: Case):
        return by_group[case.group].image_of(case)

    return TestSet([c for p in parts for c in p.cases], parts[0].identity,
                   parts[0].model_points, {}, image_of, f"sweep {root}")


def ycbv_test_set(root: str | Path, object_name: str, frame_list: str = "keyframe",
                  segmentation: str = "gt", translation: str = "gt",
                  posecnn_results: str | Path | None = None, progress: bool = True) -> TestSet:
    """YCB-Video frames of a list that show ``object_name``; O by rendering (cached).

    segmentation ``gt`` (the label image) or ``posecnn`` (its labels); translation ``gt``,
    ``posecnn`` or ``centroid`` (of the segment). PoseCNN's results are numbered by keyframe
    line, so with ``posecnn_results`` every frame of the list must be a keyframe; PoseCNN's
    poses with and without ICP then become baseline methods, a missed detection a miss.
    Every frame whose meta lists the object is a case, one without label pixels included."""
    from learn.data import SegmentOptions, YCBVSegments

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
    segments = YCBVSegments(root, object_name, ids, SegmentOptions(min_points=1))
    cid = segments.class_id
    shown, absent = data.frames_with(ids, cid)  # segments.items leaves out empty segments
    occ = occlusion_table(data, shown, progress=progress)
    cases = []
    for fid in shown:
        frame = data.read_frame(fid)
        pose = frame.pose_of(cid)
        result = (read_posecnn(posecnn_results, keyframe_index[fid])
                  if posecnn_results is not None else None)
        detected = None if result is None else result.pose_of(cid)
        pts = frame.segment(cid, result.labels if segmentation == "posecnn" else None)
        if translation == "gt":
            t = pose[:3, 3]
        elif translation == "centroid":
            t = pts.mean(axis=0).astype(float) if len(pts) else None
        else:
            t = None if detected is None else detected[:3, 3]
        occlusion = next(r["occlusion"] for r in occ[fid] if r["class_id"] == cid)
        baselines = ({} if result is None else
                     {"PoseCNN": detected, "PoseCNN+ICP": result.pose_of(cid, icp=True)})
        cases.append(Case(fid, occlusion, pts.astype(np.float64),
                          None if t is None else np.asarray(t, float), pose,
                          baselines=baselines))

    def image_of(case: Case):
        frame = data.read_frame(case.frame_id)
        return frame.color, frame.K

    return TestSet(cases, segments.identity(), segments.asset.model_points,
                   {"target absent": absent}, image_of,
                   f"YCB-Video {root} ({frame_list}, segmentation {segmentation}, "
                   f"translation {translation})")
