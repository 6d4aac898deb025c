"""The real frames' synthetic twins: sim-annotate's BOP dataset copied twice, its depth and
visible masks replaced by our render of each annotated scene (the scans at their annotated
poses, the support as the plane fitted to the real depth: sim/label/twin.py), once clean
(``OUT/clean``) and once through ``--depth-noise structured-light`` (``OUT/structured-light``).
eval-run then scores the same models on the real frames and on both twins: what differs
between the real frame and the clean twin is the sensor and what the scene holds beyond the
annotated objects, not the pose, the model or the segment's shape.

    .venv/bin/python -m studies.14_real_drill.twin --bop WORK/data/real_bop --out WORK/twin \\
        [--assets tests/data/ycb_sample/models] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import shutil
import warnings
from pathlib import Path

import cv2
import numpy as np

from sim.annotate.structured_light import StructuredLight
from sim.assets import load_catalog
from sim.core.camera import Intrinsics
from sim.formats.bop_reader import BOPSplit, gt_pose
from sim.label.twin import render_twin

ROOT = Path(__file__).resolve().parents[2]


def write_twins(bop: Path, out: Path, assets: Path, seed: int) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the scans' missing textures
        by_id = {a.class_id: a.mesh for a in load_catalog(assets)}
    frames = json.loads((bop / "annotation.json").read_text())["frames"]
    planes = {entry["image_id"]: entry["support_plane"] for entry in frames.values()}
    for variant in ("clean", "structured-light"):
        shutil.rmtree(out / variant, ignore_errors=True)
        shutil.copytree(bop, out / variant)
    split = BOPSplit(bop, "test")
    rng = np.random.default_rng(seed)
    for scene in split.scenes:
        gt = split.scene_file(scene, "scene_gt")
        for im_key, entries in gt.items():
            im = int(im_key)
            matrix, depth_scale = split.camera(scene, im)
            h, w = split.depth_m(scene, im).shape
            K = Intrinsics.from_matrix(matrix, w, h)
            twin = render_twin(K, [by_id[int(e["obj_id"])] for e in entries],
                               [gt_pose(e) for e in entries], planes[im])
            noisy = StructuredLight().apply(twin.depth, K, rng, twin.colour)
            for variant, depth in (("clean", twin.depth), ("structured-light", noisy)):
                folder = out / variant / "test" / f"{scene:06d}"
                units = np.round(depth * 1000.0 / depth_scale).astype(np.uint16)
                cv2.imwrite(str(folder / "depth" / f"{im:06d}.png"), units)
                for k in range(len(entries)):
                    mask = (twin.instance == k + 1).astype(np.uint8) * 255
                    cv2.imwrite(str(folder / "mask_visib" / f"{im:06d}_{k:06d}.png"), mask)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bop", type=Path, required=True, help="sim-annotate's BOP dataset")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--assets", type=Path, default=ROOT / "tests/data/ycb_sample/models")
    parser.add_argument("--seed", type=int, default=0, help="the structured-light draw")
    args = parser.parse_args()
    write_twins(args.bop, args.out, args.assets, args.seed)
    print(f"{args.out}/clean, {args.out}/structured-light")


if __name__ == "__main__":
    main()
