"""Fit the structured-light sensor model's parameters to real RGB-D frames and print them.

    .venv/bin/python -m studies.12_sensor_fit.fit [--frames DIR]

DIR holds ``NNNNNN-depth.png`` (uint16, 1e-4 m), ``NNNNNN-color.png`` and a BOP camera.json
(default: tests/data/real_frames). Measured with
sim/annotate/depth_stats.py:

- the missing bands at discontinuities, per frame, and per side the line
  width = edge + fx b (1/z_near - 1/z_far), fitted by least absolute deviations over the bands
  with fx (1/z_near - 1/z_far) in [40, 900] px (narrower ones are the matching window's alone,
  wider ones are few): b for each side's viewpoint, the edge in pixels;
- the inverse-depth step of the depth levels (1 to 3 m), pooled over the frames;
- the missing fraction against luminance outside the bands (each widened by 3 px), and
  p(L) = p0 exp(-L / s) fitted to its excess over the mid-grey surfaces' (64 <= L < 128) on
  4 <= L < 64 (below 4 the image is black: unlit background, out of range; above 128 a monitor
  screen of frame 000001 has no depth, glossy);
- the model's cost on each real frame (best of 20, one thread).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

from sim.annotate.depth_stats import (
    BandStats,
    inverse_depth_step,
    missing_bands,
    missing_by_luminance,
)
from sim.annotate.structured_light import StructuredLight
from sim.core.camera import Intrinsics

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_FRAMES = ROOT / "tests/data/real_frames"
FIT_RANGE = (40.0, 900.0)  # fx (1/z_near - 1/z_far), pixels: the bands the line is fitted to


def load(folder: Path) -> tuple[Intrinsics, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The camera and, per frame, (H, W) float32 depth in metres and (H, W, 3) uint8 RGB."""
    cam = json.loads((folder / "camera.json").read_text())
    k = cam["cam_K"]
    K = Intrinsics(fx=k[0], fy=k[4], cx=k[2], cy=k[5], width=cam["width"],
                   height=cam["height"])
    frames = {}
    for path in sorted(folder.glob("*-depth.png")):
        name = path.name.split("-")[0]
        depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED).astype(np.float32) * 1e-4
        colour = cv2.imread(str(folder / f"{name}-color.png"))[..., ::-1]
        frames[name] = depth, np.ascontiguousarray(colour)
    return K, frames


def lad_line(x: np.ndarray, y: np.ndarray, iterations: int = 100) -> tuple[float, float]:
    """Slope and intercept of the least-absolute-deviations line y = a x + c (reweighted
    least squares)."""
    A = np.stack([x, np.ones_like(x)], axis=1)
    coef = np.linalg.lstsq(A, y, rcond=None)[0]
    for _ in range(iterations):
        w = 1.0 / np.sqrt(np.abs(y - A @ coef) + 0.5)
        coef = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)[0]
    return float(coef[0]), float(coef[1])


def band_table(bands: dict[str, BandStats]) -> None:
    print("| frame | discontinuities | with a band | median width (px) | p25-p75 | near surface "
          "on the left |")
    print("|---|---|---|---|---|---|")
    for name, b in bands.items():
        p25, p75 = np.percentile(b.width, [25, 75])
        print(f"| {name} | {b.discontinuities} | {b.fraction_banded:.1%} | {b.median_width:.0f} "
              f"| {p25:.0f}-{p75:.0f} | {b.near_left.mean():.0%} |")
    total = sum(b.count for b in bands.values())
    disc = sum(b.discontinuities for b in bands.values())
    widths = np.concatenate([b.width for b in bands.values()])
    print(f"| all | {disc} | {total / disc:.1%} | {np.median(widths):.0f} | "
          f"{np.percentile(widths, 25):.0f}-{np.percentile(widths, 75):.0f} | |")


def fit_baselines(bands: dict[str, BandStats], fx: float) -> dict[str, tuple[float, float]]:
    """The line width = edge + b x, x = fx (1/z_near - 1/z_far), per viewpoint: "right" from
    the bands with the near surface on their right (cast by a viewpoint right of the camera),
    "left" from the others. Returns viewpoint -> (b metres, edge pixels)."""
    width = np.concatenate([b.width for b in bands.values()]).astype(np.float64)
    x = fx * np.concatenate([b.inverse_depth_gap() for b in bands.values()])
    near_left = np.concatenate([b.near_left for b in bands.values()])
    fits = {}
    for viewpoint, keep in (("right", ~near_left), ("left", near_left)):
        sel = keep & (x >= FIT_RANGE[0]) & (x <= FIT_RANGE[1])
        slope, edge = lad_line(x[sel], width[sel])
        fits[viewpoint] = (slope, edge)
        print(f"viewpoint on the {viewpoint}: {sel.sum()} bands, b = {slope:.4f} m, "
              f"edge {edge:.2f} px")
    return fits


def fit_dark(frames: dict, bands: dict[str, BandStats]) -> tuple[float, float]:
    edges = np.concatenate([np.arange(0, 64, 4), [64, 96, 128, 192, 256]]).astype(np.float64)
    depth = np.concatenate([d for d, _ in frames.values()])
    colour = np.concatenate([c for _, c in frames.values()])
    near_band = np.concatenate([cv2.dilate(b.mask().astype(np.uint8), np.ones((1, 7), np.uint8))
                                for b in bands.values()]) > 0
    stats = missing_by_luminance(depth, colour, edges, exclude=near_band)
    print("| luminance | pixels | missing |")
    print("|---|---|---|")
    for lo, hi, n, m in zip(edges[:-1], edges[1:], stats.pixels, stats.missing):
        print(f"| {lo:.0f}-{hi:.0f} | {n} | {m:.3f} |")
    mid = (edges[:-1] >= 64) & (edges[1:] <= 128)
    floor = float(stats.missing[mid] @ stats.pixels[mid] / stats.pixels[mid].sum())
    sel = (edges[:-1] >= 4) & (edges[1:] <= 64) & (stats.missing > floor)
    slope, intercept = np.polyfit(stats.centres[sel], np.log(stats.missing[sel] - floor), 1,
                                  w=np.sqrt(stats.pixels[sel]))
    p0, scale = float(np.exp(intercept)), float(-1.0 / slope)
    print(f"mid-grey surfaces (64 <= L < 128) miss {floor:.3f}; excess p(L) = {p0:.3f} "
          f"exp(-L / {scale:.1f})")
    return p0, scale


def timing(model: StructuredLight, K: Intrinsics, frames: dict) -> None:
    rng = np.random.default_rng(0)
    for name, (depth, colour) in frames.items():
        best = min(_timed(model, depth, K, rng, colour) for _ in range(20))
        print(f"{name}: structured-light {best * 1e3:.1f} ms a {depth.shape[1]}x{depth.shape[0]} "
              "frame (best of 20)")


def _timed(model, depth, K, rng, colour) -> float:
    start = time.perf_counter()
    model.apply(depth, K, rng, colour)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=Path, default=DEFAULT_FRAMES)
    args = parser.parse_args()
    K, frames = load(args.frames)
    bands = {name: missing_bands(depth) for name, (depth, _) in frames.items()}
    print(f"# {args.frames}: {len(frames)} frames, fx {K.fx}\n")
    print("## Missing bands (row scan, jumps > 3 cm)\n")
    band_table(bands)
    print("\n## Band width against fx (1/z_near - 1/z_far): width = edge + fx b (...)\n")
    print("(a band whose near surface is on its right is cast by the viewpoint on the right)")
    fits = fit_baselines(bands, K.fx)
    print("\n## Depth levels: the inverse-depth step (1 to 3 m)\n")
    for name, (depth, _) in frames.items():
        print(f"{name}: {inverse_depth_step(depth):.5f} 1/m")
    step = inverse_depth_step(np.concatenate([d for d, _ in frames.values()]))
    print(f"pooled: {step:.5f} 1/m: levels {step * 1e3:.1f} mm apart at 1 m, "
          f"{step * 4e3:.1f} mm at 2 m")
    print("\n## Missing depth against luminance, outside the bands\n")
    p0, scale = fit_dark(frames, bands)
    fitted = StructuredLight(baseline_right_m=round(fits["right"][0], 3),
                             baseline_left_m=round(fits["left"][0], 3),
                             edge_px=int(round(np.mean([e for _, e in fits.values()]))),
                             dark_missing=round(p0, 2), dark_scale=round(scale),
                             inverse_depth_step=round(step, 4))
    print("\n## Fitted (rounded) against the package's defaults\n")
    default = StructuredLight().params()
    for key, value in fitted.params().items():
        print(f"{key}: fitted {value}, default {default[key]}"
              + ("" if value == default[key] else "  <- differs"))
    print("\n## Cost\n")
    timing(StructuredLight(), K, frames)


if __name__ == "__main__":
    main()
