"""Test cases for eval: target segments of one object from our shards (or every level of a
sim-sweep), or from YCB-Video frames with ground-truth or PoseCNN segmentation and translation.

A case is one target instance: its camera-frame segment points, the translation the network's
input is centred with, its true pose and occlusion factor; a source also gives the image of a
case (for overlays) and, for YCB-Video with PoseCNN results, PoseCNN's own poses.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from learn.checkpoint import ObjectIdentity
from learn.data import DataError, ShardSegments, read_manifest
from sim.formats.ycbv_reader import YCBVideo, read_posecnn
from sim.shards import open_shard
from sim.ycbv_occlusion import occlusion_table


@dataclass
class Case:
    """frame_id: where it comes from; points (P, 3) camera frame, metres; translation (3,):
    what is subtracted from the points (the estimate); pose (4, 4): ground truth;
    baselines: method name -> (4, 4) pose of another method (PoseCNN) for this case."""

    frame_id: str
    occlusion: float
    points: np.ndarray
    translation: np.ndarray
    pose: np.ndarray
    group: str = ""
    baselines: dict[str, np.ndarray] = field(default_factory=dict)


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
    """Every target segment of ``object_name`` in a sim-generate dataset (ground-truth
    segmentation; translation ``gt`` or ``centroid``)."""
    if translation not in ("gt", "centroid"):
        raise DataError(f"--translation {translation}: synthetic data has gt or centroid")
    ds = ShardSegments(root, object_name)
    cases = []
    for index, item in enumerate(ds.items):
        pts = ds.stored_points(index).astype(np.float64)
        t = item.pose[:3, 3] if translation == "gt" else pts.mean(axis=0)
        cases.append(Case(ds.source(index), item.occlusion, pts, t, item.pose, group))

    def image_of(case: Case):
        name, frame = case.frame_id.split(":")
        with open_shard(Path(root) / name) as h5:
            if "rgb" not in h5:
                raise DataError(f"{root}/{name}: no rgb stored (needed for overlays)")
            return h5["rgb"][int(frame)], np.asarray(h5.attrs["K"])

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
    ``posecnn`` or ``centroid`` (of the segment). PoseCNN inputs need ``posecnn_results``
    and the keyframe list (its results are numbered by keyframe line); with results, PoseCNN's
    poses with and without ICP become baseline methods."""
    from learn.data import YCBVSegments

    data = YCBVideo(root)
    ids = data.frame_list(frame_list)
    needs_posecnn = segmentation == "posecnn" or translation == "posecnn"
    if segmentation not in ("gt", "posecnn"):
        raise DataError(f"--segmentation {segmentation}: expected gt or posecnn")
    if translation not in ("gt", "posecnn", "centroid"):
        raise DataError(f"--translation {translation}: expected gt, posecnn or centroid")
    if needs_posecnn and posecnn_results is None:
        raise DataError("--segmentation/--translation posecnn: give --posecnn-results DIR")
    keyframe_index = ({f: i for i, f in enumerate(data.frame_list("keyframe"))}
                      if posecnn_results is not None else {})
    segments = YCBVSegments(root, object_name, ids)
    cid = segments.class_id
    occ = occlusion_table(data, segments.items, progress=progress)
    skipped = {"target absent": segments.skipped, "not segmented": 0, "no PoseCNN result": 0}
    cases = []
    for fid in segments.items:
        frame = data.read_frame(fid)
        pose = frame.pose_of(cid)
        result = None
        if posecnn_results is not None and fid in keyframe_index:
            result = read_posecnn(posecnn_results, keyframe_index[fid])
        if needs_posecnn and (result is None or result.pose_of(cid) is None):
            skipped["no PoseCNN result"] += 1
            continue
        pts = frame.segment(cid, result.labels if segmentation == "posecnn" else None)
        if len(pts) == 0:
            skipped["not segmented"] += 1
            continue
        if translation == "gt":
            t = pose[:3, 3]
        elif translation == "centroid":
            t = pts.mean(axis=0).astype(float)
        else:
            t = result.pose_of(cid)[:3, 3]
        occlusion = next(r["occlusion"] for r in occ[fid] if r["class_id"] == cid)
        baselines = ({"PoseCNN": result.pose_of(cid), "PoseCNN+ICP": result.pose_of(cid, True)}
                     if result is not None and result.pose_of(cid) is not None else {})
        cases.append(Case(fid, occlusion, pts.astype(np.float64), np.asarray(t, float), pose,
                          baselines=baselines))

    def image_of(case: Case):
        frame = data.read_frame(case.frame_id)
        return frame.color, frame.K

    return TestSet(cases, segments.identity(), segments.asset.model_points, skipped, image_of,
                   f"YCB-Video {root} ({frame_list}, segmentation {segmentation}, "
                   f"translation {translation})")
