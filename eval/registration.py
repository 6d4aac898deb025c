"""Test sets in a registered frame: scoring a model of a built-in object on data of a real
model of it (``sim-assets register``, sim/assets/registration.py).

registration.json holds T (scan frame -> built-in frame) and three points hashes: the
built-in's, the scan's as registered, the registered copy's. Test data made from the
registered copy (``sim-generate --assets`` its folder) or from the built-in are in the built-in
frame already (a model of the copy scored on scenes of the built-in, or the other way). Test
data in the scan's own frame (YCB-Video or BOP annotations of that model) are moved: every pose
P (object -> camera) becomes P T^-1, the model points T p, the symmetry group's rotations
R S R^T, and a translation taken from a pose (``gt``, ``posecnn``) becomes that moved pose's;
a segment centroid stays. A moved test set's identity carries the registered copy's points
hash; ``check_compatible`` (eval/evaluate.py) accepts a checkpoint of the built-in or of the
copy on a test set of either.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from eval.testsets import TestSet
from learn.checkpoint import ObjectIdentity
from learn.data import DataError


def read_registration(path: str | Path) -> dict:
    """registration.json; DataError naming --registration when it is not one."""
    try:
        doc = json.loads(Path(path).read_text())
        np.asarray(doc["transform"], float).reshape(4, 4)
        for key in ("builtin_points_hash", "scan_points_hash", "registered_points_hash"):
            str(doc[key])
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise DataError(f"--registration {path}: expected the registration.json of "
                        f"sim-assets register ({exc.__class__.__name__})") from exc
    doc["folder"] = str(Path(path).parent)  # the registered copy's model folder
    return doc


def registered_side(ident: ObjectIdentity, registration: dict) -> str | None:
    """Which model of ``registration`` the test object is: "registered" (the copy in the
    built-in frame), "scan" (the scan in its own frame) or None. By the points hashes, else,
    for a model whose points were sampled anew (a BOP export's PLY of it, e.g. sim-annotate's
    dataset), by the surface (``ObjectIdentity.frame_mismatch``) against the registered copy
    in registration.json's folder and that copy moved back to the scan's frame."""
    if ident.points_hash == registration["registered_points_hash"]:
        return "registered"
    if ident.points_hash == registration["scan_points_hash"]:
        return "scan"
    folder = Path(registration.get("folder", ""))
    if ident.points is None or not (folder / "textured.obj").is_file():
        return None
    from sim.assets.loader import load_ycbv_model

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a scan's missing texture: its surface is what counts
        copy = load_ycbv_model(folder, ident.class_id)
    T_inv = np.linalg.inv(np.asarray(registration["transform"], float))
    scan_mesh = copy.mesh.copy()
    scan_mesh.apply_transform(T_inv)
    scan_points = np.asarray(copy.model_points) @ T_inv[:3, :3].T + T_inv[:3, 3]
    for side, points, mesh in (("registered", copy.model_points, copy.mesh),
                               ("scan", scan_points, scan_mesh)):
        other = ObjectIdentity(copy.name, copy.class_id, side, "", ident.symmetry,
                               np.asarray(points, np.float32), mesh)
        if other.frame_mismatch(ident) is None:
            return side
    return None


def rotated_symmetry(symmetry: dict, R: np.ndarray) -> dict:
    """A Symmetry.to_json() of an object rotated by R: elements R S R^T, axis R a."""
    discrete = [(R @ np.asarray(S) @ R.T).round(9).tolist() for S in symmetry["discrete"]]
    axis = symmetry.get("axis")
    return {**symmetry, "discrete": discrete,
            "axis": None if axis is None else (R @ np.asarray(axis)).tolist()}


def in_registered_frame(test: TestSet, registration: dict, translation: str) -> TestSet:
    """``test`` in the built-in frame of ``registration`` (module docstring); DataError when
    its object is neither the scan nor the registered copy."""
    ident = test.identity
    if ident.points_hash in (registration["registered_points_hash"],
                             registration["builtin_points_hash"]):
        return test  # in the built-in's frame already
    side = registered_side(ident, registration)
    if side == "registered":  # sampled anew: named and hashed as the copy
        return replace(test, identity=replace(
            ident, name=registration.get("name", ident.name),
            points_hash=registration["registered_points_hash"]))
    if side is None:
        raise DataError(f"--registration: the test data's {ident.name} ({ident.asset_source}) "
                        "is neither the registered scan nor its registered copy (points hash "
                        f"{ident.points_hash[:12]})")
    T = np.asarray(registration["transform"], float)
    T_inv = np.linalg.inv(T)
    R, t = T[:3, :3], T[:3, 3]

    def moved(P: np.ndarray | None) -> np.ndarray | None:
        return None if P is None else P @ T_inv

    cases = []
    for c in test.cases:
        pose, baselines = moved(c.pose), {k: moved(v) for k, v in c.baselines.items()}
        if translation == "gt":
            shift = pose[:3, 3]
        elif translation == "posecnn":
            shift = None if baselines.get("PoseCNN") is None else baselines["PoseCNN"][:3, 3]
        else:
            shift = c.translation
        cases.append(replace(c, pose=pose, baselines=baselines, translation=shift))
    points = None if ident.points is None else np.asarray(ident.points) @ R.T + t
    identity = ObjectIdentity(registration.get("name", ident.name), ident.class_id,
                              f"{ident.asset_source} (registered)",
                              registration["registered_points_hash"],
                              rotated_symmetry(ident.symmetry, R), points)
    return replace(test, cases=cases, identity=identity,
                   model_points=np.asarray(test.model_points) @ R.T + t,
                   description=f"{test.description}, in the built-in frame by "
                               f"{registration.get('name', 'registration')}")
