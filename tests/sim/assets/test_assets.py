"""The built-in catalogue and real-model loading."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from sim.assets import BUILTIN_NAMES, AssetError, builtin_asset, load_catalog
from sim.assets.builtin import BUILTIN_SPECS
from sim.assets.symmetry import check_symmetry, rotation_about
from sim.assets.ycbv_symmetry import YCBV_SYMMETRIES
from sim.core.ycbv_classes import PAPER_TARGETS, YCBV_CLASSES, YCBV_IDS

# Published YCB dimensions (Calli et al. 2015), metres, for objects not in tests/data.
PUBLISHED = {"052_extra_large_clamp": (0.037, 0.165, 0.213), "037_scissors": (0.014, 0.087, 0.200)}
PITCHER_DIAMETER_HEIGHT = (0.108, 0.235)


def surface_points(name: str, n: int, seed: int) -> np.ndarray:
    return trimesh.sample.sample_surface(builtin_asset(name).mesh, n, seed=seed)[0]


class SurfaceDistance:
    """Mean distance from points to an object's surface, the surface given by 150k samples.

    The sampling noise of this one-sided Chamfer distance is its value for an independent
    sample of the unmoved surface.
    """

    def __init__(self, name: str):
        self.tree = cKDTree(surface_points(name, 150_000, seed=2))
        self.points = surface_points(name, 2000, seed=1)
        self.noise = self(np.eye(3))

    def __call__(self, R: np.ndarray) -> float:
        return float(self.tree.query(self.points @ R.T)[0].mean())


def test_catalogue_has_targets_and_distractors():
    names = load_catalog().names
    assert set(names) == set(YCBV_CLASSES.values())  # all 21 YCB-Video objects
    assert set(PAPER_TARGETS) <= set(names)
    assert len(set(names) - set(PAPER_TARGETS)) >= 8
    assert all(YCBV_IDS[n] == builtin_asset(n).class_id for n in names)
    # the names the catalogue lists without building anything are the built-ins there are
    assert set(BUILTIN_NAMES) == set(BUILTIN_SPECS)


@pytest.mark.parametrize("name", sorted(load_catalog().names))
def test_builtin_mesh_is_a_closed_outward_solid(name):
    a = builtin_asset(name)
    assert a.mesh.is_watertight and a.mesh.is_winding_consistent
    assert a.mesh.volume > 0  # outward normals give a positive volume
    np.testing.assert_allclose(a.mesh.bounds.mean(axis=0), 0, atol=1e-6)
    assert 0.005 < a.mass < 2.0
    lo, hi = a.mesh.bounds
    assert np.all(a.model_points >= lo - 1e-9) and np.all(a.model_points <= hi + 1e-9)
    for piece in a.collision:  # each collision piece is convex: its points are its hull's
        hull = trimesh.convex.convex_hull(piece)
        assert hull.volume > 0
        assert len(piece) == len(np.unique(np.round(hull.vertices, 9), axis=0))
    assert a.symmetry.discrete.shape[1:] == (3, 3)


def real_extents(ycb_sample, name) -> np.ndarray:
    mesh = trimesh.load(ycb_sample / name / "textured.obj", force="mesh")
    return np.sort(mesh.bounding_box_oriented.primitive.extents)


@pytest.mark.parametrize("name", ["035_power_drill", "011_banana", "006_mustard_bottle",
                                  "005_tomato_soup_can", "003_cracker_box",
                                  "052_extra_large_clamp", "037_scissors"])
def test_builtin_size_matches_real_object(name, ycb_sample):
    ours = np.sort(builtin_asset(name).extents)
    real = np.array(PUBLISHED[name]) if name in PUBLISHED else real_extents(ycb_sample, name)
    np.testing.assert_allclose(ours, real, rtol=0.15)


def test_pitcher_size_matches_published():
    ext = np.sort(builtin_asset("019_pitcher_base").extents)
    np.testing.assert_allclose([ext[0], ext[2]], PITCHER_DIAMETER_HEIGHT, rtol=0.15)


def far_rotations(group: np.ndarray, count: int, min_deg: float, rng) -> np.ndarray:
    """Random rotations at least ``min_deg`` from every element of ``group``."""
    out = []
    while len(out) < count:
        R = Rotation.random(random_state=rng).as_matrix()
        dist = [np.rad2deg(Rotation.from_matrix(R @ g.T).magnitude()) for g in group]
        if min(dist) >= min_deg:
            out.append(R)
    return np.array(out)


def near_threshold_rotations(count: int, rng) -> np.ndarray:
    """Rotations of exactly 10 degrees about random axes: the hardest case for the test."""
    axes = rng.normal(size=(count, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return Rotation.from_rotvec(axes * np.deg2rad(10)).as_matrix()


@pytest.mark.parametrize("name", [
    "035_power_drill", "019_pitcher_base", "052_extra_large_clamp",
    pytest.param("011_banana", marks=pytest.mark.slow),  # the slowest two: 11-13 s each
    pytest.param("037_scissors", marks=pytest.mark.slow),
])
def test_no_rotational_self_symmetry_beyond_the_declared_group(name):
    rng = np.random.default_rng(1)
    distance = SurfaceDistance(name)
    group = builtin_asset(name).symmetry.discrete
    rotations = np.concatenate([far_rotations(group, 60, 10.0, rng),
                                *[near_threshold_rotations(40, rng) @ g for g in group]])
    worst = min(distance(R) for R in rotations)
    assert worst > 3.0 * distance.noise, (worst, distance.noise)


def test_clamp_two_fold_symmetry_is_exact():
    distance = SurfaceDistance("052_extra_large_clamp")
    group = builtin_asset("052_extra_large_clamp").symmetry.discrete
    assert len(group) == 2
    assert distance(group[1]) < 1.1 * distance.noise


def test_unknown_object_lists_valid_names():
    with pytest.raises(AssetError, match=r"unknown object 'dril'.*035_power_drill \(drill\)"):
        load_catalog().get("dril")


def test_real_ycb_folder_loads_with_warnings(ycb_sample):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        catalog = load_catalog(ycb_sample)
    missing = [str(w.message) for w in caught if "texture" in str(w.message)]
    assert len(missing) == 4 and not any("011_banana" in m for m in missing)
    drill = catalog.get("drill")
    assert drill.source.endswith("035_power_drill") and drill.class_id == 15
    assert len(drill.collision) == 9  # the o-groups of collision_vhacd.obj
    assert drill.model_points.shape == (2620, 3)
    assert catalog.get("pitcher").source == "builtin"  # not in the folder: the built-in


def test_missing_and_empty_meshes_name_the_file(tmp_path):
    (tmp_path / "foo").mkdir()
    (tmp_path / "foo" / "textured.obj").write_text("")
    with pytest.raises(AssetError, match=r"foo/textured.obj: mesh file is empty"):
        load_catalog(tmp_path)
    (tmp_path / "foo" / "textured.obj").write_text("v 0 0 0\nnot an obj\n")
    with pytest.raises(AssetError, match=r"foo/textured.obj: .*"):
        load_catalog(tmp_path)
    with pytest.raises(AssetError, match=r"--assets .*nothing: not a folder"):
        load_catalog(tmp_path / "nothing")


def test_collision_pieces_computed_when_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "models" / "mything"
    folder.mkdir(parents=True)
    mesh = trimesh.creation.annulus(0.03, 0.05, 0.04)  # concave: a ring
    mesh.export(folder / "textured.obj")
    thing = load_catalog(tmp_path / "models").get("mything")
    assert thing.class_id == 22 and len(thing.collision) >= 2
    assert list((tmp_path / "cache" / "vhacd").glob("*.obj"))  # cached for the next load


def test_bop_folder_in_millimetres_with_symmetries(tmp_path):
    box = trimesh.creation.box((40.0, 60.0, 100.0))  # mm
    box.export(tmp_path / "obj_000007.ply")
    flip = np.diag([1.0, -1.0, -1.0, 1.0]).ravel().tolist()
    (tmp_path / "models_info.json").write_text(json.dumps(
        {"7": {"diameter": 123.0, "symmetries_discrete": [flip]}}))
    obj = load_catalog(tmp_path).get("obj_000007")
    np.testing.assert_allclose(np.sort(obj.extents), [0.04, 0.06, 0.1], atol=1e-9)
    assert obj.symmetry.kind == "discrete" and len(obj.symmetry.discrete) == 2


@pytest.mark.parametrize("name", sorted(YCBV_CLASSES.values()))
def test_builtin_declared_symmetry_maps_the_mesh_onto_itself(name):
    a = builtin_asset(name)
    check = check_symmetry(a.mesh, a.symmetry.discrete, a.symmetry.axis)
    assert check.passed, (check.error, check.tolerance)


@pytest.mark.parametrize("name", ["019_pitcher_base", "051_large_clamp", "037_scissors"])
def test_builtin_mesh_reloads_watertight_with_trimesh_defaults(name, tmp_path):
    """Vertices nanometres apart used to be welded on load, opening the mesh."""
    builtin_asset(name).mesh.export(tmp_path / "textured.obj")
    reloaded = trimesh.load(tmp_path / "textured.obj", force="mesh")  # process=True welds
    assert reloaded.is_watertight and reloaded.is_winding_consistent
    tree = cKDTree(builtin_asset(name).mesh.vertices)
    assert not tree.query_pairs(1e-6)


def test_symmetry_check_rejects_what_is_not_a_symmetry(ycb_sample):
    """On the real scans: the soup can turns freely about its axis, the drill not at all."""
    can = trimesh.load(ycb_sample / "005_tomato_soup_can" / "textured.obj", force="mesh")
    assert check_symmetry(can, np.eye(3)[None], np.array([0.0, 0.0, 1.0])).passed
    assert not check_symmetry(can, np.eye(3)[None], np.array([1.0, 0.0, 0.0])).passed
    drill = trimesh.load(ycb_sample / "035_power_drill" / "textured.obj", force="mesh")
    for axis in np.eye(3):
        half_turn = np.stack([np.eye(3), rotation_about(axis, np.pi)])
        assert not check_symmetry(drill, half_turn, None).passed


def test_all_21_ycbv_objects_have_a_declaration():
    assert set(YCBV_SYMMETRIES) == set(YCBV_CLASSES.values())
    kinds = {n: d.resolve(builtin_asset(n).mesh).kind for n, d in YCBV_SYMMETRIES.items()}
    assert kinds["052_extra_large_clamp"] == "discrete" and kinds["024_bowl"] == "continuous"
    assert kinds["035_power_drill"] == kinds["011_banana"] == kinds["037_scissors"] == "none"
    group = YCBV_SYMMETRIES["036_wood_block"].resolve(builtin_asset("036_wood_block").mesh)
    assert len(group.discrete) == 8  # quarter turns about its long axis, and the end flip


def test_real_ycb_models_load_with_their_declared_symmetry(ycb_sample):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sample's missing textures
        catalog = load_catalog(ycb_sample)
    can = catalog.get("soup_can")
    assert can.source.endswith("005_tomato_soup_can") and can.symmetry.kind == "continuous"
    assert abs(can.symmetry.axis[2]) > 0.99  # the can's axis, refined to the scan
    box = catalog.get("cracker_box")
    assert box.symmetry.kind == "discrete" and len(box.symmetry.discrete) == 4
    assert catalog.get("drill").symmetry.kind == "none"


def ycbv_models_folder(root, name: str, mesh: trimesh.Trimesh):
    folder = root / name
    folder.mkdir(parents=True)
    mesh.export(folder / "textured.obj")
    (folder / "collision_vhacd.obj").write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in mesh.convex_hull.vertices))
    return root


def test_failing_declaration_warns_and_models_info_overrides(tmp_path):
    marker = builtin_asset("040_large_marker").mesh  # along x; YCB-Video's marker is along y
    root = ycbv_models_folder(tmp_path / "models", "040_large_marker", marker)
    with pytest.warns(UserWarning, match=r"YCB-Video declaration of 040_large_marker .* does not "
                                         r"map the model onto itself.*without symmetry"):
        assert load_catalog(root).get("marker").symmetry.kind == "none"
    (root / "models_info.json").write_text(json.dumps(
        {"18": {"symmetries_continuous": [{"axis": [1, 0, 0], "offset": [0, 0, 0]}]}}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        marker_sym = load_catalog(root).get("marker").symmetry
    assert marker_sym.kind == "continuous" and np.allclose(marker_sym.axis, [1, 0, 0])
    (root / "models_info.json").write_text(json.dumps({"040_large_marker": {
        "symmetries_continuous": [{"axis": [0, 1, 0], "offset": [0, 0, 0]}]}}))
    with pytest.warns(UserWarning, match=r"models_info.json of 040_large_marker"):
        assert load_catalog(root).get("marker").symmetry.kind == "none"
