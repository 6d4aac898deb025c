"""How real our depth looks: each annotated real frame re-rendered, a sensor model applied, and
the result compared with the real sensor's depth.

The scenes: the frames of tests/data/real_frames with their annotation (``sim-annotate``'s
scene_gt.json and annotation.json in tests/data/real_frames/annotation): the scans of
tests/data/ycb_sample at their annotated poses and the support as a plane fitted to the real
depth (a 4 m slab, grey). The comparison covers the objects and 25 pixels around them, less the
pixels where the real depth shows something we did not model (valid and more than 3 cm from
our clean render: other objects), and less the slab past the real table's edge. The models see
our flat render's colour, as in generation (--colour real gives them the real frame's: the
scans here have no textures, so dark parts such as the drill's handle are not dark in ours).
For each model (``none``, ``edge-dropout``,
``structured-light``; --seeds draws each):

- missing-depth IoU: |real missing & ours missing| / |real missing | ours missing|, pooled
  over the frames;
- missing bands at discontinuities (sim/annotate/depth_stats.py ``missing_bands``, bands
  starting in the region): median width (pixels), and the fraction of discontinuities banded;
- the depth residual's spread on surfaces seen by both (1.4826 x MAD of depth - clean render,
  mm) per distance bin; the real one also holds the annotation's and the scans' own error.

Goals: structured-light's IoU at least twice edge-dropout's, its median band width within a
factor 1.5 of the real frames'. Prints a table and writes JSON (--json).

    .venv/bin/python scripts/bench_realism.py --json docs/results/realism.json
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import cv2
import numpy as np
import trimesh

from sim.annotate.depth_models import DEPTH_NOISE_MODELS, depth_noise_model
from sim.annotate.depth_stats import missing_bands
from sim.assets import load_catalog
from sim.label.frames import CameraFile, read_frame
from sim.render.renderer import Renderer, to_render_mesh

ROOT = Path(__file__).resolve().parent.parent
AROUND_PX = 25
UNMODELLED_M = 0.03
DISTANCE_BINS = (0.6, 0.8, 1.0, 1.2, 1.6)  # metres
SUPPORT_GREY = 128


def support_mesh() -> trimesh.Trimesh:
    """A 4 x 4 m slab 1 cm thick, its top face at z = 0 of its frame."""
    slab = trimesh.creation.box((4.0, 4.0, 0.01))
    slab.apply_translation([0.0, 0.0, -0.005])
    slab.visual.face_colors = [SUPPORT_GREY, SUPPORT_GREY, SUPPORT_GREY, 255]
    return slab


def plane_pose(normal: np.ndarray, offset: float, near: np.ndarray) -> np.ndarray:
    """(4, 4) camera pose of the slab: its z along the plane's normal, its origin the point of
    the plane n . x = d nearest ``near``."""
    n = np.asarray(normal, float)
    x = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(n, x), n], axis=1)
    pose[:3, 3] = near - (near @ n - offset) * n
    return pose


def render_scene(camera, scans: list, poses: list[np.ndarray], plane: dict):
    """Clean (H, W) z-depth, flat (H, W, 3) colour, the objects' (H, W) mask and the support's
    (H, W) mask."""
    with Renderer(camera) as renderer:
        nodes = [renderer.add(to_render_mesh(m), P) for m, P in zip(scans, poses)]
        centre = np.mean([P[:3, 3] for P in poses], axis=0)
        slab = renderer.add(to_render_mesh(support_mesh()),
                            plane_pose(plane["normal"], plane["offset"], centre))
        instance, depth = renderer.instances(np.eye(4), nodes, [slab])
        colour = renderer.rgb(np.eye(4))
    return depth, colour, (instance > 0) & (instance < 255), instance == 255


def real_support(real: np.ndarray, clean: np.ndarray, support: np.ndarray,
                 objects: np.ndarray) -> np.ndarray:
    """(H, W) bool: where the real frame shows the support: the slab's pixels whose real depth
    lies within 1 cm of it, with the objects closed over holes and bands (31 px) so that a
    sensor's gaps on the table and beside the objects count, while the slab's pixels past the
    real table's edge do not."""
    on = (support & (real > 0) & (np.abs(real - clean) < 0.01)) | objects
    kernel = np.ones((31, 31), np.uint8)
    return support & (cv2.morphologyEx(on.astype(np.uint8), cv2.MORPH_CLOSE, kernel) > 0)


def robust_spread(x: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(x - np.median(x)))) if len(x) > 20 else float("nan")


class Tally:
    """Pooled counts of one depth source (the real sensor or a model) over frames and draws."""

    def __init__(self):
        self.inter = self.union = 0
        self.widths: list[np.ndarray] = []
        self.banded = self.discontinuities = 0
        self.residuals: list[tuple[np.ndarray, np.ndarray]] = []  # (clean z, residual)
        self.images = 0

    def add(self, depth, clean, region, real_missing=None):
        self.images += 1
        missing = (depth == 0) & region
        if real_missing is not None:
            self.inter += int((missing & real_missing).sum())
            self.union += int((missing | real_missing).sum())
        bands = missing_bands(depth)
        keep = region[bands.row, bands.col]
        self.widths.append(bands.width[keep])
        self.banded += int(keep.sum())
        self.discontinuities += bands.discontinuities  # over the image: a rate, not a count
        seen = region & (depth > 0) & (clean > 0) & (np.abs(depth - clean) < UNMODELLED_M)
        self.residuals.append((clean[seen], depth[seen] - clean[seen]))

    def result(self) -> dict:
        widths = np.concatenate(self.widths)
        z = np.concatenate([c for c, _ in self.residuals])
        r = np.concatenate([d for _, d in self.residuals])
        spread = {f"{lo:.1f}-{hi:.1f} m": robust_spread(r[(z >= lo) & (z < hi)]) * 1000
                  for lo, hi in zip(DISTANCE_BINS[:-1], DISTANCE_BINS[1:])}
        return {"missing_iou": self.inter / self.union if self.union else None,
                "bands_per_image": len(widths) / self.images,
                "median_band_px": float(np.median(widths)) if len(widths) else None,
                "p90_band_px": float(np.percentile(widths, 90)) if len(widths) else None,
                "residual_spread_mm": spread}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=Path, default=ROOT / "tests/data/real_frames")
    parser.add_argument("--annotation", type=Path,
                        default=ROOT / "tests/data/real_frames/annotation")
    parser.add_argument("--assets", type=Path, default=ROOT / "tests/data/ycb_sample/models")
    parser.add_argument("--seeds", type=int, default=3, help="noise draws per model and frame")
    parser.add_argument("--colour", choices=["rendered", "real"], default="rendered",
                        help="the surface colour the models see: our flat render's (default, "
                             "as in generation) or the real frame's")
    parser.add_argument("--json", default="bench_realism.json")
    args = parser.parse_args()

    camera = CameraFile.read(args.frames / "camera.json")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the scans' missing textures
        catalog = load_catalog(args.assets)
        by_id = {a.class_id: a for a in catalog}
    scene_gt = json.loads((args.annotation / "scene_gt.json").read_text())
    frames = json.loads((args.annotation / "annotation.json").read_text())["frames"]
    tallies = {"real": Tally(), **{m: Tally() for m in DEPTH_NOISE_MODELS}}
    for frame_id, entry in frames.items():
        frame = read_frame(args.frames, frame_id, camera)
        gts = scene_gt[str(entry["image_id"])]
        poses = []
        for g in gts:
            P = np.eye(4)
            P[:3, :3] = np.reshape(g["cam_R_m2c"], (3, 3))
            P[:3, 3] = np.asarray(g["cam_t_m2c"]) / 1000.0
            poses.append(P)
        scans = [by_id[g["obj_id"]].mesh for g in gts]
        clean, colour, objects, support = render_scene(frame.camera, scans, poses,
                                                       entry["support_plane"])
        around = cv2.dilate(objects.astype(np.uint8), np.ones((2 * AROUND_PX + 1,) * 2)) > 0
        unmodelled = (frame.depth > 0) & (np.abs(frame.depth - clean) > UNMODELLED_M)
        modelled = objects | real_support(frame.depth, clean, support, objects)
        region = around & modelled & ~unmodelled
        real_missing = (frame.depth == 0) & region
        tallies["real"].add(frame.depth, clean, region)
        for name in DEPTH_NOISE_MODELS:
            model = depth_noise_model(name)
            for seed in range(args.seeds):
                rng = np.random.default_rng(seed)
                surface = frame.rgb if args.colour == "real" else colour
                tallies[name].add(model.apply(clean, frame.camera, rng, surface), clean, region,
                                  real_missing)
    result = {name: t.result() for name, t in tallies.items()}
    real_width = result["real"]["median_band_px"]
    sl, old = result["structured-light"], result["edge-dropout"]
    result["goals"] = {
        "iou_ratio_new_over_old": sl["missing_iou"] / old["missing_iou"],
        "band_width_ratio_new_over_real": sl["median_band_px"] / real_width,
        "met": bool(sl["missing_iou"] >= 2 * old["missing_iou"]
                    and 1 / 1.5 <= sl["median_band_px"] / real_width <= 1.5)}
    bins = list(result["real"]["residual_spread_mm"])
    print("| depth | missing IoU | bands an image | median band px | p90 band px | "
          + " | ".join(f"spread {b} (mm)" for b in bins) + " |")
    print("|---|---|---|---|---|" + "---|" * len(bins))
    for name in ("real", *DEPTH_NOISE_MODELS):
        r = result[name]
        iou = "-" if r["missing_iou"] is None else f"{r['missing_iou']:.3f}"
        width = "-" if r["median_band_px"] is None else f"{r['median_band_px']:.0f}"
        p90 = "-" if r["p90_band_px"] is None else f"{r['p90_band_px']:.0f}"
        spreads = " | ".join(f"{v:.1f}" for v in r["residual_spread_mm"].values())
        print(f"| {name} | {iou} | {r['bands_per_image']:.0f} | {width} | {p90} | {spreads} |")
    goals = result["goals"]
    print(f"\nstructured-light / edge-dropout missing IoU: {goals['iou_ratio_new_over_old']:.2f} "
          f"(goal >= 2); band width / real: {goals['band_width_ratio_new_over_real']:.2f} "
          f"(goal 0.67-1.5); goals {'met' if goals['met'] else 'NOT met'}")
    with open(args.json, "w") as fh:
        json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
