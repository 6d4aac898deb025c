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
  mm) per distance bin, and its correlation between pixels 1 and 4 columns apart; the real one
  also holds the annotation's and the scans' own error;
- the edge profile: the missing fraction at each column offset from the clean render's depth
  jumps (row neighbours more than 3 cm apart, in the region), offset 0 the far side's first
  pixel, negative offsets on the near surface, apart for jumps whose near surface is on the
  left (the band right of it) and on the right.

Goals: structured-light's IoU at least twice edge-dropout's, its median band width within a
factor 1.5 of the real frames'. Prints the tables and writes JSON (--json). ``--set KEY=VALUE``
(repeated) scores structured-light with other parameters (python -m studies.12_sensor_fit.sweep).

    .venv/bin/python scripts/bench_realism.py --json docs/results/realism.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import warnings
from pathlib import Path

import cv2
import numpy as np

from sim.annotate.depth_models import DEPTH_NOISE_MODELS, depth_noise_model
from sim.annotate.depth_stats import missing_bands
from sim.assets import load_catalog
from sim.formats.bop_reader import gt_pose
from sim.label.frames import CameraFile, read_frame
from sim.label.twin import render_twin

ROOT = Path(__file__).resolve().parent.parent
AROUND_PX = 25
UNMODELLED_M = 0.03
DISTANCE_BINS = (0.6, 0.8, 1.0, 1.2, 1.6)  # metres
LAGS = (1, 4)  # columns apart, for the residual's correlation
OFFSETS = np.arange(-6, 13)  # columns from a jump's far side, for the edge profile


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
        self.pairs: dict[int, list[np.ndarray]] = {lag: [] for lag in LAGS}  # (2, n) each
        self.profile = np.zeros((2, 2, len(OFFSETS)))  # side, (missing, pixels), offset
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
        residual = depth - clean
        for lag in LAGS:
            both = seen[:, :-lag] & seen[:, lag:]
            self.pairs[lag].append(np.stack([residual[:, :-lag][both], residual[:, lag:][both]]))
        self.profile += edge_profile(depth == 0, clean, region)

    def result(self) -> dict:
        widths = np.concatenate(self.widths)
        z = np.concatenate([c for c, _ in self.residuals])
        r = np.concatenate([d for _, d in self.residuals])
        spread = {f"{lo:.1f}-{hi:.1f} m": robust_spread(r[(z >= lo) & (z < hi)]) * 1000
                  for lo, hi in zip(DISTANCE_BINS[:-1], DISTANCE_BINS[1:])}
        correlation = {}
        for lag, pairs in self.pairs.items():
            a, b = np.concatenate(pairs, axis=1)
            correlation[f"{lag} px"] = (float(np.corrcoef(a, b)[0, 1])
                                        if len(a) > 20 and a.std() > 0 else None)
        missing, pixels = self.profile[:, 0], self.profile[:, 1]
        fraction = [[float(m / n) if n else None for m, n in zip(*side)]
                    for side in zip(missing, pixels)]
        return {"missing_iou": self.inter / self.union if self.union else None,
                "bands_per_image": len(widths) / self.images,
                "median_band_px": float(np.median(widths)) if len(widths) else None,
                "p90_band_px": float(np.percentile(widths, 90)) if len(widths) else None,
                "residual_spread_mm": spread, "residual_correlation": correlation,
                "edge_profile": {"offsets": OFFSETS.tolist(),
                                 "near_left": fraction[0], "near_right": fraction[1]}}


def edge_profile(missing: np.ndarray, clean: np.ndarray, region: np.ndarray) -> np.ndarray:
    """(2, 2, len(OFFSETS)): per side of the clean render's depth jumps (0: the near surface on
    the left, the far one from the next column on; 1: mirrored), the count of ``missing``
    pixels and of pixels in ``region`` at each offset from the far side's first pixel."""
    out = np.zeros((2, 2, len(OFFSETS)))
    step = clean[:, 1:] - clean[:, :-1]
    w = clean.shape[1]
    jumps = ((step > UNMODELLED_M) & (clean[:, :-1] > 0),
             (step < -UNMODELLED_M) & (clean[:, 1:] > 0))
    for side, jump in enumerate(jumps):
        r, c = np.nonzero(jump)  # the pair (c, c + 1)
        for i, offset in enumerate(OFFSETS):
            col = c + 1 + offset if side == 0 else c - offset
            ok = (col >= 0) & (col < w)
            inside = region[r[ok], col[ok]]
            out[side, 0, i] = (missing[r[ok], col[ok]] & inside).sum()
            out[side, 1, i] = inside.sum()
    return out


def _figure(value, form: str) -> str:
    return "-" if value is None or np.isnan(value) else format(value, form)


def print_tables(result: dict) -> None:
    names = ("real", *DEPTH_NOISE_MODELS)
    bins = list(result["real"]["residual_spread_mm"])
    print("| depth | missing IoU | bands an image | median band px | p90 band px | "
          + " | ".join(f"spread {b} (mm)" for b in bins)
          + " | " + " | ".join(f"correlation {lag} px" for lag in LAGS) + " |")
    print("|---|---|---|---|---|" + "---|" * (len(bins) + len(LAGS)))
    for name in names:
        r = result[name]
        cells = [_figure(r["missing_iou"], ".3f"), f"{r['bands_per_image']:.0f}",
                 _figure(r["median_band_px"], ".0f"), _figure(r["p90_band_px"], ".0f"),
                 *(_figure(v, ".1f") for v in r["residual_spread_mm"].values()),
                 *(_figure(v, ".2f") for v in r["residual_correlation"].values())]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\nEdge profile: the missing fraction by column offset from the clean render's jumps "
          "(0: the far surface's first pixel; negative: the near surface)\n")
    print("| depth | near surface | " + " | ".join(f"{o:+d}" for o in OFFSETS) + " |")
    print("|---|---|" + "---|" * len(OFFSETS))
    for name in names:
        for side in ("near_left", "near_right"):
            fractions = result[name]["edge_profile"][side]
            print(f"| {name} | {side.split('_')[1]} | "
                  + " | ".join(_figure(f, ".2f") for f in fractions) + " |")
    goals = result["goals"]
    print(f"\nstructured-light / edge-dropout missing IoU: {goals['iou_ratio_new_over_old']:.2f} "
          f"(goal >= 2); band width / real: {goals['band_width_ratio_new_over_real']:.2f} "
          f"(goal 0.67-1.5); goals {'met' if goals['met'] else 'NOT met'}")


def with_settings(model, settings: list[str], parser: argparse.ArgumentParser):
    """``model`` (a dataclass) with ``KEY=VALUE`` settings, each value of its field's type;
    a parser error naming the setting for an unknown key or a value of the wrong kind."""
    fields = {f.name: f for f in dataclasses.fields(model)}
    changes = {}
    for setting in settings:
        key, _, value = setting.partition("=")
        if key not in fields:
            parser.error(f"--set {setting}: expected KEY=VALUE, KEY one of {', '.join(fields)}")
        kind = type(getattr(model, key))
        try:
            changes[key] = kind(value)
        except ValueError:
            parser.error(f"--set {setting}: expected {'an integer' if kind is int else 'a number'}")
    return dataclasses.replace(model, **changes)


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
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a structured-light parameter (sim/annotate/structured_light.py), "
                             "repeated for several")
    parser.add_argument("--json", default="bench_realism.json")
    args = parser.parse_args()
    models = {name: depth_noise_model(name) for name in DEPTH_NOISE_MODELS}
    models["structured-light"] = with_settings(models["structured-light"], args.set, parser)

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
        scans = [by_id[g["obj_id"]].mesh for g in gts]
        twin = render_twin(frame.camera, scans, [gt_pose(g) for g in gts],
                           entry["support_plane"])
        clean, colour, objects, support = twin.depth, twin.colour, twin.objects, twin.support
        around = cv2.dilate(objects.astype(np.uint8), np.ones((2 * AROUND_PX + 1,) * 2)) > 0
        unmodelled = (frame.depth > 0) & (np.abs(frame.depth - clean) > UNMODELLED_M)
        modelled = objects | real_support(frame.depth, clean, support, objects)
        region = around & modelled & ~unmodelled
        real_missing = (frame.depth == 0) & region
        tallies["real"].add(frame.depth, clean, region)
        for name, model in models.items():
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
    result["structured_light_params"] = models["structured-light"].params()
    print_tables(result)
    with open(args.json, "w") as fh:
        json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
