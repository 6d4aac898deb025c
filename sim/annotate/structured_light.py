"""A structured-light depth sensor (Kinect v1 / Asus Xtion kind), its depth registered to the
colour camera, with parameters fitted to real frames (studies/12_sensor_fit/README.md).

What it does to a rendered (H, W) z-depth, in this order:

1. Shadows. The colour camera sits between the projector and the IR camera, so a point it
   sees is lost when the projector cannot light it or the IR camera cannot see it: a band of
   missing depth beside every near surface, on both sides, of width
   fx * b * (1/z_near - 1/z_far) for the viewpoint b metres to that side, plus ``edge_px``
   pixels more on the far surface (the matching window's margin at a discontinuity; a jump of
   more than ``edge_jump_m`` whose shadow is under a pixel wide still gets one pixel and the
   margin).
   Disparity-space rule, per row: the viewpoint ``baseline_left_m`` to the left sees pixel u
   at column u + fx b / z; u is shadowed where a pixel to its left lands at a larger or equal
   column (it is nearer and covers u from there): a running maximum per row. The viewpoint
   ``baseline_right_m`` to the right is the same rule on the mirrored rows (a reversed running
   minimum). Pixels without depth (background) shadow nothing.
2. Outlines: within ``outline_px`` of a depth jump (either side; a surface that steep too) a
   pixel loses its depth with probability ``outline_missing``, in patches of ``patch_px``
   (the values chosen by the missing-depth IoU of scripts/bench_realism.py on the three
   annotated frames of tests/data/real_frames, tried by hand over 2-5 px and 0.3-1.0: a fit,
   not a held-out check).
3. Dark surfaces: a pixel whose colour has luminance L (0-255, BT.601) loses its depth with
   probability ``dark_missing`` * exp(-L / ``dark_scale``), drawn from the generator. Without
   a colour image this step is skipped.
4. Axial noise: Gaussian, sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 metres (Nguyen, Izadi and
   Lovell 2012; ``DepthNoise.axial_sigma``).
5. Disparity quantisation: 1/z rounded to a multiple of ``inverse_depth_step`` (1/m), so the
   depths take the levels 1 / (k step): 2.9 mm apart at 1 m, 11.6 mm at 2 m.

float32 throughout; about 6 ms a 640x480 frame on one core on the real frames (the study's
timing; more on cluttered rendered frames: docs/reproduce.md). The noise uses OpenCV's
generator, seeded from ``rng`` (``standard_normal``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from sim.annotate.depth_noise import DepthNoise
from sim.core.camera import Intrinsics


@dataclass(frozen=True)
class StructuredLight:
    """The fitted sensor (studies/12_sensor_fit/README.md); ``apply`` adds its artefacts."""

    baseline_right_m: float = 0.042  # the viewpoint right of the colour camera: bands on the
    #                                  left of near surfaces
    baseline_left_m: float = 0.029  # the viewpoint to its left: bands on their right
    edge_px: int = 3  # missing pixels added to each band on the far surface
    edge_jump_m: float = 0.03  # a jump this large between row neighbours has a band of at
    #                            least one pixel (plus edge_px) where the shadow has none
    dark_missing: float = 0.23  # probability of missing depth at luminance 0
    dark_scale: float = 18.0  # luminance over which that probability falls by e
    inverse_depth_step: float = 0.0029  # 1/m: quantisation of 1/z
    outline_px: int = 3  # pixels either side of a depth discontinuity ...
    outline_missing: float = 0.8  # ... that lose their depth with this probability
    patch_px: int = 4  # the outline's drops come in patches of about this many pixels

    name = "structured-light"
    uses_colour = True

    def params(self) -> dict:
        return asdict(self)

    def apply(self, depth: np.ndarray, K: Intrinsics, rng: np.random.Generator,
              colour: np.ndarray | None = None) -> np.ndarray:
        """(H, W) float32 z-depth in metres (0 = none) and optional (H, W, 3) uint8 RGB of the
        same view -> (H, W) float32 sensor depth, 0 where missing."""
        z = np.asarray(depth, np.float32)
        valid = z > 0
        lost = self.shadows(z, valid, K.fx)
        lost |= self.outline(z, rng)
        if colour is not None:
            lost |= self.dark(colour, rng)
        noisy = standard_normal(z.shape, rng)
        noisy *= DepthNoise.axial_sigma(z)
        noisy += z
        lost |= ~valid | (noisy <= 0)
        noisy[lost] = 1.0
        # 1/z to the nearest level k step, then back: z = 1 / (k step)
        levels = np.rint(np.float32(1.0 / self.inverse_depth_step) / noisy)
        np.maximum(levels, 1.0, out=levels)
        levels *= np.float32(self.inverse_depth_step)
        out = np.reciprocal(levels, out=levels)
        out[lost] = 0.0
        return out

    def shadows(self, z: np.ndarray, valid: np.ndarray, fx: float) -> np.ndarray:
        """(H, W) bool: the pixels of float32 depth ``z`` (``valid`` where > 0) that either
        viewpoint cannot see, each band widened by ``edge_px`` on its far side."""
        inv = np.reciprocal(z, where=valid, out=np.zeros_like(z))
        step = z[:, 1:] - z[:, :-1]  # (H, W - 1): the jump from each pixel to its right
        far_right = (step > np.float32(self.edge_jump_m)) & valid[:, :-1]
        far_left = (step < np.float32(-self.edge_jump_m)) & valid[:, 1:]
        lost = covered(inv, valid, far_right, fx * self.baseline_left_m, self.edge_px)
        lost |= covered(inv, valid, far_left, fx * self.baseline_right_m, self.edge_px,
                        from_right=True)
        return lost

    def outline(self, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(H, W) bool: drops where the depth within ``outline_px`` pixels (a square window)
        spans more than ``edge_jump_m`` (near a jump, on either side, or on a surface that
        steep), with probability ``outline_missing``, drawn in patches: one uniform draw per
        ``patch_px`` x ``patch_px`` cell, enlarged bilinearly."""
        window = np.ones((2 * self.outline_px + 1,) * 2, np.uint8)
        span = cv2.dilate(z, window)
        span -= cv2.erode(z, window)
        h, w = z.shape
        cells = rng.random((-(-h // self.patch_px), -(-w // self.patch_px)), dtype=np.float32)
        u = cv2.resize(cells, (cells.shape[1] * self.patch_px, cells.shape[0] * self.patch_px),
                       interpolation=cv2.INTER_LINEAR)[:h, :w]
        return (span > np.float32(self.edge_jump_m)) & (u < np.float32(self.outline_missing))

    def dark(self, colour: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(H, W) bool: the dark-surface drops for (H, W, 3) uint8 RGB ``colour``."""
        table = (self.dark_missing * np.exp(-np.arange(256) / self.dark_scale)).astype(
            np.float32)
        p = cv2.LUT(cv2.cvtColor(np.ascontiguousarray(colour), cv2.COLOR_RGB2GRAY), table)
        return rng.random(p.shape, dtype=np.float32) < p


def standard_normal(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """(H, W) float32 standard normal samples: OpenCV's generator (a quarter of numpy's cost),
    seeded with one draw of ``rng``, so that the result depends on ``rng`` alone."""
    cv2.setRNGSeed(int(rng.integers(2**31)))
    out = np.empty(shape, np.float32)
    cv2.randn(out, 0.0, 1.0)
    return out


def running_max(values: np.ndarray, reach: int, from_right: bool = False) -> np.ndarray:
    """(H, W) float32: per row, the maximum of ``values`` over the ``reach`` columns up to and
    including each (a running maximum from the row's start where ``reach`` >= W); with
    ``from_right``, over the ``reach`` columns from each to its right. Doubling steps with
    OpenCV's max: log2(reach) passes, a third of np.maximum.accumulate's cost."""
    out, spare = values.copy(), values.copy()
    step = 1
    while step < reach and step < values.shape[1]:
        if from_right:
            cv2.max(out[:, :-step], out[:, step:], dst=spare[:, :-step])
            spare[:, -step:] = out[:, -step:]
        else:
            cv2.max(out[:, step:], out[:, :-step], dst=spare[:, step:])
            spare[:, :step] = out[:, :step]
        out, spare = spare, out
        step *= 2
    return out


def covered(inv_z: np.ndarray, valid: np.ndarray, far: np.ndarray, shift: float, edge_px: int,
            from_right: bool = False) -> np.ndarray:
    """(H, W) bool: the pixels a viewpoint ``shift`` / fx metres to the left (``from_right``:
    to the right) cannot see, plus ``edge_px`` more on the far side of each such run. inv_z:
    (H, W) float32 1/z (1/m, 0 where invalid), valid: (H, W) bool, far: (H, W - 1) bool, for
    each pair of row neighbours, whether the one on the far side (right of the pair from the
    left, left of it from the right) lies more than the jump threshold behind the other, which
    is valid: it counts as covered (the band a shadow leaves under a pixel wide); shift: fx
    times that baseline (pixel metres).

    From the left, the viewpoint sees pixel u at column u + shift / z; u is covered where a
    pixel to its left lands at a larger or equal column (a running maximum per row). From the
    right, the same rule on the mirrored rows: computed on the rows as they are, in the
    mirrored column numbers, so that it is bit for bit the left rule on flipped images.
    Invalid pixels cover none."""
    w = inv_z.shape[1]
    seen = np.multiply(inv_z, np.float32(shift))
    columns = np.arange(w, dtype=np.float32)
    seen += columns[::-1] if from_right else columns  # the mirrored column of u is W - 1 - u
    seen[~valid] = -np.inf
    cover = running_max(seen, int(np.ceil(shift * inv_z.max())) + 1, from_right)
    shadow = np.zeros(valid.shape, bool)
    if from_right:  # u is covered by a pixel right of it; the far side is to the left
        np.greater_equal(cover[:, 1:], seen[:, :-1], out=shadow[:, :-1])
        shadow[:, :-1] |= far
    else:
        np.greater_equal(cover[:, :-1], seen[:, 1:], out=shadow[:, 1:])
        shadow[:, 1:] |= far
    shadow &= valid
    # each run grown by edge_px on its far side: the OR over a window of edge_px + 1 columns
    # ending (from the right: starting) at each pixel, a binary dilation
    window = np.ones((1, edge_px + 1), np.uint8)
    anchor = (0, 0) if from_right else (edge_px, 0)
    return cv2.dilate(shadow.view(np.uint8), window, anchor=anchor).view(bool)
