"""A test set moved into a registered frame: every physical point stays where the camera sees
it, translations follow their poses, symmetries turn with the frame."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.registration import (
    in_registered_frame,
    read_registration,
    registered_side,
    rotated_symmetry,
)
from eval.testsets import Case, TestSet, YCBVFrameRef
from learn.checkpoint import ObjectIdentity
from learn.data import DataError
from sim.core.geometry import transform_points

NONE = {"kind": "none", "discrete": np.eye(3)[None].tolist(), "axis": None}


def rigid(rotvec, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rotation.from_rotvec(rotvec).as_matrix(), t
    return T


def scan_frame_test_set(rng) -> TestSet:
    points = rng.normal(scale=0.05, size=(40, 3))
    cases = []
    for i in range(3):
        pose = rigid(rng.normal(size=3), [0.1 * i, 0.0, 0.8])
        detected = rigid(rng.normal(size=3), [0.1 * i, 0.01, 0.8])
        cases.append(Case(YCBVFrameRef(Path("ycbv"), f"0048/{i:06d}"), 0.1 * i,
                          transform_points(points, pose), pose[:3, 3].copy(), pose,
                          baselines={"PoseCNN": detected, "PoseCNN+ICP": None}))
    identity = ObjectIdentity("035_power_drill", 15, "ycbv/models", "scan", NONE, points)
    return TestSet(cases, identity, points, {}, "fixture")


REGISTRATION = {"transform": rigid([0.0, 0.0, np.pi / 2], [0.01, 0.02, 0.03]).tolist(),
                "builtin_points_hash": "builtin", "scan_points_hash": "scan",
                "registered_points_hash": "registered", "name": "035_power_drill"}


@pytest.mark.parametrize("translation", ["gt", "posecnn", "centroid"])
def test_every_point_stays_where_the_camera_sees_it(translation):
    test = scan_frame_test_set(np.random.default_rng(0))
    moved = in_registered_frame(test, REGISTRATION, translation)
    assert moved.identity.points_hash == "registered"
    for before, after in zip(test.cases, moved.cases):
        for P, Q in ((before.pose, after.pose),
                     (before.baselines["PoseCNN"], after.baselines["PoseCNN"])):
            assert np.allclose(transform_points(test.model_points, P),
                               transform_points(moved.model_points, Q))
        assert after.baselines["PoseCNN+ICP"] is None
        expected = {"gt": after.pose[:3, 3], "posecnn": after.baselines["PoseCNN"][:3, 3],
                    "centroid": before.translation}[translation]
        assert np.allclose(after.translation, expected)
        assert np.array_equal(after.points, before.points)  # the camera's data do not move
    # the built-in frame's origin is T's image of the scan's: here 1, 2, 3 cm from it
    T = np.asarray(REGISTRATION["transform"])
    origin_cam = test.cases[0].pose @ np.linalg.inv(T) @ [0, 0, 0, 1]
    assert np.allclose(moved.cases[0].pose[:3, 3], origin_cam[:3])


def test_data_of_the_registered_copy_stay_and_other_models_are_refused():
    test = scan_frame_test_set(np.random.default_rng(1))
    copy = TestSet(test.cases, ObjectIdentity("035_power_drill", 15, "m", "registered", NONE),
                   test.model_points, {}, "copy")
    assert in_registered_frame(copy, REGISTRATION, "gt") is copy
    other = TestSet(test.cases, ObjectIdentity("035_power_drill", 15, "m", "other", NONE),
                    test.model_points, {}, "other")
    with pytest.raises(DataError, match="neither the registered scan nor"):
        in_registered_frame(other, REGISTRATION, "gt")


def test_symmetry_turns_with_the_frame():
    half_turn_x = Rotation.from_rotvec([np.pi, 0, 0]).as_matrix()
    sym = {"kind": "continuous", "discrete": [np.eye(3).tolist(), half_turn_x.tolist()],
           "axis": [0.0, 0.0, 1.0]}
    R = Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix()  # x -> y, z stays
    out = rotated_symmetry(sym, R)
    assert np.allclose(out["discrete"][1], Rotation.from_rotvec([0, np.pi, 0]).as_matrix())
    assert np.allclose(out["axis"], [0, 0, 1]) and out["kind"] == "continuous"


def test_a_file_that_is_not_a_registration_is_refused_by_flag(tmp_path):
    bad = tmp_path / "r.json"
    bad.write_text(json.dumps({"transform": [[1, 0], [0, 1]]}))
    with pytest.raises(DataError, match=r"--registration .*r.json: expected"):
        read_registration(bad)
    good = tmp_path / "g.json"
    good.write_text(json.dumps(REGISTRATION))
    assert read_registration(good)["name"] == "035_power_drill"


def test_a_model_sampled_anew_is_recognised_by_its_surface(scan_scenes, ycb_sample, tmp_path):
    """A BOP export's PLY of the scan (or of its registered copy) has other points than the
    scan's, so no hash matches: the surface decides which side it is."""
    import warnings

    from sim.assets import load_catalog
    from sim.assets.loader import load_models_folder
    from sim.formats.bop_writer import write_models

    registration = read_registration(scan_scenes[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sample's missing textures
        scan = load_catalog(ycb_sample).get("drill")
        copy = load_catalog(scan_scenes[0].parent.parent).get("drill")
        banana = load_catalog(ycb_sample).get("banana")
    sides = {}
    for label, asset in (("scan", scan), ("copy", copy), ("banana", banana)):
        write_models(tmp_path / label, [asset])
        (bop,) = load_models_folder(tmp_path / label)
        ident = ObjectIdentity.of_asset(bop, label)
        assert ident.points_hash not in (registration["scan_points_hash"],
                                         registration["registered_points_hash"])
        sides[label] = registered_side(ident, registration)
    assert sides == {"scan": "scan", "copy": "registered", "banana": None}


def test_data_of_the_built_in_stay_in_its_frame():
    """Scenes of the built-in are in its frame already: a model of the registered copy is
    scored on them as they are."""
    test = scan_frame_test_set(np.random.default_rng(2))
    builtin = TestSet(test.cases, ObjectIdentity("035_power_drill", 15, "b", "builtin", NONE),
                      test.model_points, {}, "built-in")
    assert in_registered_frame(builtin, REGISTRATION, "gt") is builtin
