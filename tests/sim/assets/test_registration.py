"""Registration of a scanned model to a built-in: a known transform recovered, files moved."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from sim.assets import builtin_asset, load_catalog
from sim.assets.registration import cube_rotations, kabsch, register, transform_obj
from sim.cli.assets import main as assets_main


def test_cube_rotations_are_the_24_proper_ones():
    R = cube_rotations()
    assert R.shape == (24, 3, 3)
    assert np.allclose(np.linalg.det(R), 1) and np.allclose(R @ R.transpose(0, 2, 1), np.eye(3))
    assert len({tuple(r.ravel()) for r in R}) == 24


def test_kabsch_recovers_a_rigid_motion():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(50, 3))
    R_true = Rotation.random(random_state=1).as_matrix()
    R, t = kabsch(a, a @ R_true.T + [0.1, -0.2, 0.3])
    assert np.allclose(R, R_true) and np.allclose(t, [0.1, -0.2, 0.3])


def test_a_moved_copy_of_the_drill_registers_back_uniquely():
    """The built-in drill moved by a known rotation (100 degrees) and translation (5 cm): the
    registration undoes it within 1 degree and 1 mm, the residual is under 1 mm, and the best
    pose more than 20 degrees away fits clearly worse (the drill has no symmetry)."""
    mesh = builtin_asset("035_power_drill").mesh
    R_true = Rotation.from_rotvec(np.deg2rad(100) * np.array([1, 2, 3]) / np.sqrt(14))
    T_true = np.eye(4)
    T_true[:3, :3], T_true[:3, 3] = R_true.as_matrix(), [0.05, -0.02, 0.03]
    moved = mesh.copy()
    moved.apply_transform(T_true)
    reg = register(moved, mesh, samples=1500)
    undo = np.linalg.inv(T_true)
    angle = Rotation.from_matrix(reg.transform[:3, :3] @ undo[:3, :3].T).magnitude()
    assert np.rad2deg(angle) < 1.0
    assert np.linalg.norm(reg.transform @ T_true - np.eye(4), axis=0)[3] < 1e-3
    assert reg.scan_to_builtin.mean < 1e-3 and reg.builtin_to_scan.mean < 1e-3
    assert reg.ratio > 1.5 and reg.runner_up_angle_deg > 20


def test_transform_obj_moves_vertices_and_normals_only(tmp_path):
    src = tmp_path / "a.obj"
    src.write_text("mtllib textured.mtl\nv 1 0 0\nv 0 1 0 0.5 0.5 0.5\nvn 1 0 0\n"
                   "vt 0.25 0.75\nf 1/1/1 2/1/1 1/1/1\n")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    T[:3, 3] = [1, 2, 3]
    transform_obj(src, tmp_path / "b.obj", T)
    lines = (tmp_path / "b.obj").read_text().splitlines()
    assert lines[0] == "mtllib textured.mtl" and lines[4:] == ["vt 0.25 0.75",
                                                               "f 1/1/1 2/1/1 1/1/1"]
    v1, v2, vn = (np.array(line.split()[1:], float) for line in lines[1:4])
    assert np.allclose(v1, [1, 3, 3]) and np.allclose(v2, [0, 2, 3, 0.5, 0.5, 0.5])
    assert np.allclose(vn, [0, 1, 0])  # rotated, not moved


@pytest.mark.slow
def test_register_cli_writes_a_model_in_the_built_in_frame(ycb_sample, tmp_path, capsys):
    out = tmp_path / "registered"
    assert assets_main(["--assets", str(ycb_sample), "register", "drill", "--out",
                        str(out)]) == 0
    assert "registered 035_power_drill" in capsys.readouterr().out
    doc = json.loads((out / "035_power_drill" / "registration.json").read_text())
    drill = load_catalog(out).get("drill")
    assert doc["registered_points_hash"] == drill.points_hash()
    assert doc["builtin_points_hash"] == builtin_asset("035_power_drill").points_hash()
    # the written mesh is the scan moved by the recorded transform, face for face
    scan = trimesh.load(ycb_sample / "035_power_drill" / "textured.obj", force="mesh",
                        process=False)
    moved = trimesh.load(out / "035_power_drill" / "textured.obj", force="mesh", process=False)
    T = np.array(doc["transform"])
    assert np.allclose(scan.vertices @ T[:3, :3].T + T[:3, 3], moved.vertices, atol=1e-6)
    # the real scan is not the procedural drill: millimetres apart, but one pose fits best
    assert 1.0 < doc["scan_to_builtin_mm"]["mean"] < 10.0
    assert doc["uniqueness_ratio"] > 1.2


def test_register_refuses_an_object_without_a_loaded_model(ycb_sample, tmp_path, capsys):
    assert assets_main(["--assets", str(ycb_sample), "register", "clamp", "--out",
                        str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sim-assets: error: register clamp: --assets has no model")
    assert not (tmp_path / "r").exists()
