"""sim-annotate on a real frame: the pose of the shipped annotation found again, and the BOP
files read back with plain json / OpenCV and with our BOP reader; bad input in one line."""

from __future__ import annotations

import json
import warnings

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.cli.annotate import main
from sim.formats.bop_reader import BOPSplit
from tests.helpers import REAL_FRAMES

SCENE = "test/000000"


@pytest.fixture(scope="module")
def drill_bop(tmp_path_factory, ycb_sample):
    out = tmp_path_factory.mktemp("annotate") / "bop"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sample's missing textures
        code = main(["--frames", str(REAL_FRAMES), "--assets", str(ycb_sample), "--objects",
                     "drill", "--boxes", str(REAL_FRAMES / "boxes.json"), "--out", str(out),
                     "--starts", "40"])
    assert code == 0
    return out


def load(path):
    return json.loads(path.read_text())


def test_the_drill_pose_is_the_shipped_annotations(drill_bop):
    (mine,) = load(drill_bop / SCENE / "scene_gt.json")["1"]
    shipped = load(REAL_FRAMES / "annotation" / "scene_gt.json")["1"][0]
    assert mine["obj_id"] == shipped["obj_id"] == 15
    R_a, R_b = (np.reshape(g["cam_R_m2c"], (3, 3)) for g in (mine, shipped))
    assert np.degrees(Rotation.from_matrix(R_a.T @ R_b).magnitude()) < 1.0
    assert np.linalg.norm(np.subtract(mine["cam_t_m2c"], shipped["cam_t_m2c"])) < 2.0  # mm
    (fit,) = load(drill_bop / "annotation.json")["frames"]["000001"]["instances"]
    assert fit["residual_mm"] < 5.0 and fit["unambiguous"] and fit["ambiguity_ratio"] > 1.5


def test_files_read_back_as_bop_defines_them(drill_bop):
    scene = drill_bop / SCENE
    camera = load(scene / "scene_camera.json")["1"]
    assert camera["depth_scale"] == 0.1
    assert np.allclose(camera["cam_K"], load(REAL_FRAMES / "camera.json")["cam_K"])
    depth = cv2.imread(str(scene / "depth" / "000001.png"), cv2.IMREAD_UNCHANGED)
    real = cv2.imread(str(REAL_FRAMES / "000001-depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and (depth == real).all()  # the sensor's depth, as read
    rgb = cv2.imread(str(scene / "rgb" / "000001.png"))
    assert (rgb == cv2.imread(str(REAL_FRAMES / "000001-color.png"))).all()
    full = cv2.imread(str(scene / "mask" / "000001_000000.png"), cv2.IMREAD_UNCHANGED) > 0
    visib = cv2.imread(str(scene / "mask_visib" / "000001_000000.png"),
                       cv2.IMREAD_UNCHANGED) > 0
    (info,) = load(scene / "scene_gt_info.json")["1"]
    assert visib.sum() == info["px_count_visib"] and not (visib & ~full).any()
    assert info["px_count_all"] == full.sum()  # the drill lies inside the image
    assert info["px_count_valid"] == np.count_nonzero(full & (real > 0))
    assert info["visib_fract"] == pytest.approx(info["px_count_visib"] / info["px_count_all"])
    ys, xs = np.nonzero(visib)
    assert info["bbox_visib"] == [xs.min(), ys.min(), xs.max() - xs.min(), ys.max() - ys.min()]
    assert load(drill_bop / "test_targets_bop19.json") == [
        {"im_id": 1, "inst_count": 1, "obj_id": 15, "scene_id": 0}]
    (inst,) = BOPSplit(drill_bop, "test").instances(15)
    assert (inst.scene_id, inst.im_id, inst.gt_id) == (0, 1, 0)
    assert (drill_bop / "models" / "obj_000015.ply").exists()
    assert (drill_bop / "overlays" / "000001.png").exists()


def test_bad_input_is_one_line_and_writes_nothing(drill_bop, ycb_sample, tmp_path, capsys):
    common = ["--frames", str(REAL_FRAMES), "--assets", str(ycb_sample),
              "--boxes", str(REAL_FRAMES / "boxes.json")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main([*common, "--out", str(drill_bop)]) == 2
        assert "--out" in capsys.readouterr().err and (drill_bop / "annotation.json").exists()
        assert main([*common, "--objects", "pitcher", "--out", str(tmp_path / "a")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--objects: no box in --boxes for 019_pitcher_base" in err
        assert main([*common, "--objects", "nothing", "--out", str(tmp_path / "b")]) == 2
        assert "unknown object 'nothing'" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.slow
@pytest.mark.timeout(1200)  # seven objects, 200 starts each: 4 minutes alone, more beside others
def test_every_shipped_instance_is_annotated_again(ycb_sample, tmp_path):
    """The whole annotation of tests/data (seven instances, 200 starts each: minutes)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["--frames", str(REAL_FRAMES), "--assets", str(ycb_sample), "--boxes",
                     str(REAL_FRAMES / "boxes.json"), "--out", str(tmp_path / "bop")]) == 0
    mine = load(tmp_path / "bop" / SCENE / "scene_gt.json")
    shipped = load(REAL_FRAMES / "annotation" / "scene_gt.json")
    assert mine.keys() == shipped.keys()
    for im in shipped:
        for a, b in zip(mine[im], shipped[im], strict=True):
            R_a, R_b = (np.reshape(g["cam_R_m2c"], (3, 3)) for g in (a, b))
            assert np.degrees(Rotation.from_matrix(R_a.T @ R_b).magnitude()) < 1.0
            assert np.linalg.norm(np.subtract(a["cam_t_m2c"], b["cam_t_m2c"])) < 2.0
    fits = load(tmp_path / "bop" / "annotation.json")["frames"]
    assert all(i["residual_mm"] < 5.0 for f in fits.values() for i in f["instances"])
