"""studies/14_real_drill/twin.py: the twins of an annotated real frame hold our render of its
scans where the real depth has them, clean and through the structured-light model."""

import json
import shutil

import cv2
import numpy as np

from tests.helpers import ROOT, study_module

FRAMES = ROOT / "tests/data/real_frames"


def annotated_bop(root):
    """A BOP test split of real frame 000001 with its annotation (the five scans' poses)."""
    gt = json.loads((FRAMES / "annotation/scene_gt.json").read_text())["1"]
    camera = json.loads((FRAMES / "camera.json").read_text())
    folder = root / "test" / "000000"
    for sub in ("depth", "mask_visib", "rgb"):
        (folder / sub).mkdir(parents=True)
    shutil.copy(FRAMES / "000001-depth.png", folder / "depth" / "000001.png")
    shutil.copy(FRAMES / "000001-color.png", folder / "rgb" / "000001.png")
    (folder / "scene_gt.json").write_text(json.dumps({"1": gt}))
    (folder / "scene_camera.json").write_text(json.dumps(
        {"1": {"cam_K": camera["cam_K"], "depth_scale": camera["depth_scale"]}}))
    shutil.copy(FRAMES / "annotation/annotation.json", root / "annotation.json")
    return gt


def test_the_twins_depth_is_the_real_depth_where_the_annotation_fits(tmp_path):
    gt = annotated_bop(tmp_path / "bop")
    study_module("twin").write_twins(tmp_path / "bop", tmp_path / "twin",
                                     ROOT / "tests/data/ycb_sample/models", 0)
    real = cv2.imread(str(FRAMES / "000001-depth.png"), cv2.IMREAD_UNCHANGED) * 1e-4
    scene = tmp_path / "twin" / "{}" / "test" / "000000"
    clean = cv2.imread(str(scene).format("clean") + "/depth/000001.png",
                       cv2.IMREAD_UNCHANGED) * 1e-4
    noisy = cv2.imread(str(scene).format("structured-light") + "/depth/000001.png",
                       cv2.IMREAD_UNCHANGED) * 1e-4
    drill = cv2.imread(str(scene).format("clean") + "/mask_visib/000001_000000.png")[..., 0] > 0
    assert gt[0]["obj_id"] == 15 and drill.sum() > 2000  # the drill, seen
    both = drill & (real > 0) & (clean > 0)
    assert np.median(np.abs(real[both] - clean[both])) < 0.005  # the fit's 2.1 mm residual
    assert (noisy[drill] == 0).mean() > (clean[drill] == 0).mean()  # the sensor's holes
    lost = noisy > 0
    k = 1.0 / (noisy[lost] * 0.0029)  # the quantised levels, within the 0.1 mm storage
    assert np.abs(noisy[lost] - 1.0 / (np.round(k) * 0.0029)).max() < 6e-5
