"""Annotated real frames as a BOP dataset (bop_toolkit's ``bop_datasets_format.md``), the
layout of a real test split::

    OUT/camera.json, OUT/models/ (obj_NNNNNN.ply in mm, models_info.json)
    OUT/test/000000/scene_camera.json, scene_gt.json, scene_gt_info.json
    OUT/test/000000/rgb/IIIIII.png, depth/IIIIII.png (the real depth, as read)
    OUT/test/000000/mask/IIIIII_GGGGGG.png, mask_visib/IIIIII_GGGGGG.png (0 / 255)
    OUT/test_targets_bop19.json

All frames of a folder are images of scene 0, the image id the frame's number (``000001`` -> 1),
the instances (gt ids) in the boxes file's order. Ours beside them, which BOP's tools ignore:
``annotation.json`` (each fit's residual and uniqueness, each frame's support plane) and
``overlays/IIIIII.png`` (each frame's fits drawn).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from sim.formats.bop_writer import json_by_id, write_models
from sim.label.annotate import LabelledFrame
from sim.label.frames import LabelError
from sim.label.overlay import fit_overlay

SPLIT = "test"
SCENE = 0
DEPTH_SCALE_MM = 0.1  # written depth: millimetres per unit (value / 10,000 = metres)


def image_id(frame_id: str) -> int:
    """The BOP image id of a frame (its number); LabelError when it has none."""
    if not frame_id.isdigit():
        raise LabelError(f"--boxes: frame {frame_id!r}: expected a frame number such as 000001")
    return int(frame_id)


def check_out(out: Path) -> None:
    """LabelError when ``out`` already holds files (nothing written before is overwritten)."""
    if out.exists() and any(out.iterdir()):
        raise LabelError(f"--out {out}: not empty; give a new folder")


def write_bop_dataset(out: Path, labelled: list[LabelledFrame], options: dict) -> None:
    """Write every labelled frame; ``options`` (the command's settings) go to annotation.json."""
    scene = out / SPLIT / f"{SCENE:06d}"
    for sub in ("rgb", "depth", "mask", "mask_visib"):
        (scene / sub).mkdir(parents=True, exist_ok=True)
    (out / "overlays").mkdir(exist_ok=True)
    cameras, gts, infos, targets, frames = {}, {}, {}, [], {}
    for item in labelled:
        im = image_id(item.frame.frame_id)
        K = item.frame.camera
        cameras[im] = {"cam_K": K.K.ravel().tolist(), "depth_scale": DEPTH_SCALE_MM}
        gts[im] = [{"cam_R_m2c": i.fit.pose[:3, :3].ravel().tolist(),
                    "cam_t_m2c": (i.fit.pose[:3, 3] * 1000.0).tolist(),
                    "obj_id": i.asset.class_id} for i in item.instances]
        infos[im] = [i.info.to_json() for i in item.instances]
        _write_images(scene, im, item)
        counts: dict[int, int] = {}
        for i in item.instances:
            counts[i.asset.class_id] = counts.get(i.asset.class_id, 0) + 1
        targets += [{"im_id": im, "inst_count": n, "obj_id": o, "scene_id": SCENE}
                    for o, n in sorted(counts.items())]
        frames[item.frame.frame_id] = {"image_id": im, "support_plane": item.plane.to_json(),
                                       "instances": [i.summary() for i in item.instances]}
    for name, content in (("scene_camera", cameras), ("scene_gt", gts),
                          ("scene_gt_info", infos)):
        (scene / f"{name}.json").write_text(json_by_id(content))
    (out / "test_targets_bop19.json").write_text(json.dumps(targets, indent=1) + "\n")
    K = labelled[0].frame.camera
    (out / "camera.json").write_text(json.dumps(
        {"cx": K.cx, "cy": K.cy, "depth_scale": DEPTH_SCALE_MM, "fx": K.fx, "fy": K.fy,
         "height": K.height, "width": K.width}, indent=2, sort_keys=True) + "\n")
    assets = {i.asset.class_id: i.asset for item in labelled for i in item.instances}
    write_models(out / "models", [assets[c] for c in sorted(assets)])
    (out / "annotation.json").write_text(json.dumps(
        {"options": options, "frames": frames}, indent=1) + "\n")


def _write_images(scene: Path, im: int, item: LabelledFrame) -> None:
    frame = item.frame
    cv2.imwrite(str(scene / "rgb" / f"{im:06d}.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    depth = np.round(frame.depth / (DEPTH_SCALE_MM / 1000.0)).astype(np.uint16)
    cv2.imwrite(str(scene / "depth" / f"{im:06d}.png"), depth)
    overlay = frame.rgb
    for gt_id, i in enumerate(item.instances):
        name = f"{im:06d}_{gt_id:06d}.png"
        cv2.imwrite(str(scene / "mask" / name), i.full_mask.astype(np.uint8) * 255)
        cv2.imwrite(str(scene / "mask_visib" / name), i.visible_mask.astype(np.uint8) * 255)
        overlay = fit_overlay(overlay, i.full_mask, i.visible_mask,
                              f"{i.asset.name} {i.residual * 1000:.1f} mm")
    cv2.imwrite(str(scene.parent.parent / "overlays" / f"{im:06d}.png"),
                cv2.cvtColor(overlay, cv2.COLOR_RGB2BGR))
