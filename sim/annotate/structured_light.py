"""A structured-light depth sensor (Kinect v1 / Asus Xtion kind), its depth registered to the
colour camera, with parameters fitted to real frames (studies/12_sensor_fit/README.md).

What it does to a rendered (H, W) z-depth, in this order:

1. Shadows. The colour camera sits between the projector and the IR camera, so a point it
   sees is lost when the projector cannot light it or the IR camera cannot see it: a band of
   missing depth beside every near surface, on both sides, of width
   fx * b * (1/z_near - 1/z_far) for the viewpoint b metres to that side, plus ``edge_px``
   pixels more on the far surface (a jump of more than ``edge_jump_m`` whose shadow is under a
   pixel wide still gets one pixel and the margin). The bands of the viewpoint on the left
   (those right of near surfaces) also take ``near_px`` pixels of the near surface: the real
   frames lose the near surface's right border there, and keep its left border (the matching
   window straddling the edge; measured around the annotated scans' edges by
   scripts/bench_realism.py's edge profile).
   Disparity-space rule, per row: the viewpoint ``baseline_left_m`` to the left sees pixel u
   at column u + fx b / z; u is shadowed where a pixel to its left lands at a larger or equal
   column (it is nearer and covers u from there): a running maximum per row. The viewpoint
   ``baseline_right_m`` to the right is the same rule on the mirrored rows. Pixels without
   depth (background) shadow nothing.
2. Outlines: within ``outline_px`` of a depth jump (either side; a surface that steep too)
   pixels lose their depth in patches of ``patch_px``: where a uniform field drawn per patch
   and enlarged bilinearly is under ``outline_missing`` (the enlarged field crowds towards its
   middle, so at 0.8 about 0.94 of those pixels drop; tests/sim/annotate/test_structured_light.py).
3. Dark surfaces: a ``patch_px`` x ``patch_px`` cell whose centre has luminance L
   (0-255, BT.601) loses its depth with probability ``dark_missing`` * exp(-L /
   ``dark_scale``). Without a colour image this step is skipped.
4. Axial noise: Gaussian, sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 metres (Nguyen, Izadi and
   Lovell 2012; ``DepthNoise.axial_sigma``), correlated over about 2 pixels (``axial_noise``).
5. Disparity quantisation: 1/z rounded to a multiple of ``inverse_depth_step`` (1/m), so the
   depths take the levels 1 / (k step): 2.9 mm apart at 1 m, 11.6 mm at 2 m.

``near_px``, ``edge_px``, ``outline_px`` and ``outline_missing`` were chosen by the
missing-depth IoU of scripts/bench_realism.py on the three annotated frames of
tests/data/real_frames (python -m studies.12_sensor_fit.sweep: a fit, not a held-out check).

float32 throughout; about 3.5 ms a 640x480 cluttered frame on one core (docs/reproduce.md,
"Depth sensor models"). Every random draw (the outline's patches, the dark surfaces' cells,
the axial noise) comes from OpenCV's generator (the calling thread's, reseeded with one draw
of ``rng``), so that the result depends on ``rng`` and OpenCV's version alone (the generator
records the latter). Depth under about fx b / 32000 (1 mm) is refused: the shadow rule's
fixed point has no room for it. ``VERSION`` 2 (near_px, the cells and the correlated noise)
gives other depth than version 1 (whose manifests record no version) for the same seed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from sim.annotate.depth_noise import DepthNoise
from sim.core.camera import Intrinsics

VERSION = 2


@dataclass(frozen=True)
class StructuredLight:
    """The fitted sensor (studies/12_sensor_fit/README.md); ``apply`` adds its artefacts."""

    baseline_right_m: float = 0.042  # the viewpoint right of the colour camera: bands on the
    #                                  left of near surfaces
    baseline_left_m: float = 0.029  # the viewpoint to its left: bands on their right
    near_px: int = 8  # near-surface pixels the left viewpoint's bands also take
    edge_px: int = 1  # missing pixels added to each band on the far surface
    edge_jump_m: float = 0.03  # a jump this large between row neighbours has a band of at
    #                            least one pixel (plus edge_px) where the shadow has none
    dark_missing: float = 0.23  # probability of missing depth at luminance 0
    dark_scale: float = 18.0  # luminance over which that probability falls by e
    inverse_depth_step: float = 0.0029  # 1/m: quantisation of 1/z
    outline_px: int = 2  # pixels either side of a depth discontinuity ...
    outline_missing: float = 0.8  # ... that lose their depth with this probability
    patch_px: int = 4  # the outline's drops come in patches of about this many pixels

    name = "structured-light"
    uses_colour = True

    def params(self) -> dict:
        """The parameters, and ``version``: what the manifest records."""
        return {"version": VERSION, **asdict(self)}

    def apply(self, depth: np.ndarray, K: Intrinsics, rng: np.random.Generator,
              colour: np.ndarray | None = None) -> np.ndarray:
        """(H, W) float32 z-depth in metres (0 = none) and optional (H, W, 3) uint8 RGB of the
        same view -> (H, W) float32 sensor depth, 0 where missing."""
        z = np.asarray(depth, np.float32)
        valid = z > 0
        cv2.setRNGSeed(int(rng.integers(2**31)))
        lost = self.shadows(z, valid, K.fx)
        lost |= self.outline(z)
        if colour is not None:
            lost |= self.dark(colour)
        noisy = axial_noise(z)
        noisy += z
        lost |= ~valid | (noisy <= 0)
        # 1/z to the nearest level k step, then back: z = 1 / (k step); depths beyond
        # 1 / (2 step), 172 m, are not modelled (k = 0)
        levels = cv2.divide(1.0 / self.inverse_depth_step, noisy, dtype=cv2.CV_32S)
        out = cv2.divide(1.0 / self.inverse_depth_step, levels, dtype=cv2.CV_32F)
        np.copyto(out, np.float32(0.0), where=lost)
        return out

    def shadows(self, z: np.ndarray, valid: np.ndarray, fx: float) -> np.ndarray:
        """(H, W) bool: the pixels of float32 depth ``z`` (``valid`` where > 0) that either
        viewpoint cannot see, each band widened by ``edge_px`` on its far side, and the left
        viewpoint's by ``near_px`` on its near side."""
        if not valid.any():
            return np.zeros(z.shape, bool)
        inv = cv2.divide(1.0, z)  # 1/m; -inf where there is no depth: it covers nothing
        np.copyto(inv, np.float32(-np.inf), where=~valid)
        step = z[:, 1:] - z[:, :-1]  # (H, W - 1): the jump from each pixel to its right
        far_right = (step > np.float32(self.edge_jump_m)) & valid[:, :-1]
        far_left = (step < np.float32(-self.edge_jump_m)) & valid[:, 1:]
        lost = covered(inv, valid, far_right, fx * self.baseline_left_m, self.edge_px,
                       self.near_px)
        lost |= covered(inv, valid, far_left, fx * self.baseline_right_m, self.edge_px, 0,
                        from_right=True)
        return lost

    def outline(self, z: np.ndarray) -> np.ndarray:
        """(H, W) bool: drops where the depth within ``outline_px`` pixels (a square window)
        spans more than ``edge_jump_m`` (near a jump, on either side, or on a surface that
        steep; depth in whole millimetres), in patches: where one uniform draw of OpenCV's
        generator per ``patch_px`` x ``patch_px`` cell, enlarged bilinearly, is under
        ``outline_missing``."""
        window = np.ones((2 * self.outline_px + 1,) * 2, np.uint8)
        mm = cv2.multiply(z, 1000.0, dtype=cv2.CV_16U)  # whole millimetres
        span = cv2.morphologyEx(mm, cv2.MORPH_GRADIENT, window)  # max - min over the window
        h, w = z.shape
        cells = np.empty((-(-h // self.patch_px), -(-w // self.patch_px)), np.uint8)
        cv2.randu(cells, 0, 256)  # 0-255, uniform
        u = cv2.resize(cells, (cells.shape[1] * self.patch_px, cells.shape[0] * self.patch_px),
                       interpolation=cv2.INTER_LINEAR)[:h, :w]
        return (span > round(self.edge_jump_m * 1000)) & (u < round(256 * self.outline_missing))

    def dark(self, colour: np.ndarray) -> np.ndarray:
        """(H, W) bool: the dark-surface drops for (H, W, 3) uint8 RGB ``colour``, in
        ``patch_px`` x ``patch_px`` cells: a cell loses its depth with probability p(L) of the
        luminance of its central 2 x 2 pixels' mean colour (OpenCV's bilinear shrinking: its
        centre where the image's sides are multiples of ``patch_px``, within 2 px otherwise;
        one uniform draw of OpenCV's generator per cell)."""
        table = (self.dark_missing * np.exp(-np.arange(256) / self.dark_scale)).astype(
            np.float32)
        h, w = colour.shape[:2]
        n = self.patch_px
        centres = cv2.resize(np.ascontiguousarray(colour), (-(-w // n), -(-h // n)),
                             interpolation=cv2.INTER_LINEAR)  # the mean of each cell's centre
        p = cv2.LUT(cv2.cvtColor(centres, cv2.COLOR_RGB2GRAY), table)
        u = np.empty(p.shape, np.float32)
        cv2.randu(u, 0.0, 1.0)
        drop = (u < p).view(np.uint8)
        return cv2.resize(drop, (drop.shape[1] * n, drop.shape[0] * n),
                          interpolation=cv2.INTER_NEAREST)[:h, :w].view(bool)


def axial_noise(z: np.ndarray) -> np.ndarray:
    """(H, W) float32 axial noise (metres) for float32 z-depth ``z``: normal, of standard
    deviation ``DepthNoise.axial_sigma`` at the depth of each 2 x 2 block's first pixel, and
    correlated over about 2 pixels. Drawn from OpenCV's generator at half the resolution and
    enlarged bilinearly: each pixel then weighs four samples by 3/4 and 1/4 along each axis, of
    variance (9 + 1)^2 / 16^2 = 0.390625, which the draw's standard deviation 1.6 =
    1 / sqrt(0.390625) makes 1; on the outermost rows and columns one sample along that axis
    (1.6 times the variance, 2.56 at the corners). The real frames' depth
    errors are correlated over several pixels (scripts/bench_realism.py's residual
    correlation)."""
    h, w = z.shape
    half = np.asarray(DepthNoise.axial_sigma(z[::2, ::2]), np.float32)
    draws = np.empty(half.shape, np.float32)
    cv2.randn(draws, 0.0, 1.6)
    half *= draws
    return cv2.resize(half, (half.shape[1] * 2, half.shape[0] * 2),
                      interpolation=cv2.INTER_LINEAR)[:h, :w]


def running_max(values: np.ndarray, reach: int, from_right: bool = False) -> np.ndarray:
    """(H, W) of ``values``' dtype (int16 or float32): per row, the maximum of ``values``
    over at least the ``reach`` columns up to and including each (a running maximum from the
    row's start where ``reach`` >= W); with ``from_right``, over those from each to its right.
    Doubling steps with OpenCV's max: log2(reach) passes, a third of np.maximum.accumulate's
    cost."""
    out, spare = values.copy(), np.empty_like(values)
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
            near_px: int = 0, from_right: bool = False) -> np.ndarray:
    """(H, W) bool: the pixels a viewpoint ``shift`` / fx metres to the left (``from_right``:
    to the right) cannot see, plus ``edge_px`` more on the far side of each such run and
    ``near_px`` on the near side of each jump. inv_z: (H, W) float32 1/z (1/m, -inf where there
    is no depth), valid: (H, W) bool, where there is depth, far: (H, W - 1) bool, for each pair
    of row neighbours, whether the one on the far side (right of the pair from the left, left
    of it from the right) lies more than the jump threshold behind the other, which has depth:
    it counts as covered (the band a shadow leaves under a pixel wide); shift: fx times that
    baseline (pixel metres).

    From the left, the viewpoint sees pixel u at column u + shift / z; u is covered where a
    pixel to its left lands at a larger or equal column (a running maximum per row over the
    columns that can reach u: shift (max 1/z - min 1/z) of them), the columns in int16 fixed
    point (1/scale pixels, scale = 32767 // (W + shift max 1/z + 1): 1/37 to 1/46 px at 640
    columns and 0.5 m, 1/21 at 5 cm), so that only landings within that of each other can be
    taken for a tie; ValueError where depth is too near for scale 1. From the right, the
    same rule on the mirrored rows, computed on the rows as they are, in the mirrored column
    numbers: bit for bit the left rule on flipped images. Pixels without depth cover none and
    are never covered."""
    w = inv_z.shape[1]
    low, high, _, _ = cv2.minMaxLoc(inv_z, valid.view(np.uint8))
    # the column each pixel lands at, in 1/scale pixels, in int16: scale as fine as fits
    scale = int(32767 // (w + shift * high + 1))
    if scale < 1:
        raise ValueError(f"structured-light: depth {1 / high:.2g} m is too near for {w} columns "
                         f"(at least {shift / (32767 - w - 1):.2g} m)")
    seen = cv2.multiply(inv_z, float(shift * scale), dtype=cv2.CV_16S)  # -32768: no depth
    columns = np.arange(0, w * scale, scale, dtype=np.int16)
    seen += columns[::-1] if from_right else columns  # the mirrored column of u is W - 1 - u
    #                     (no depth: under -32768 + W scale, below every pixel with depth)
    cover = running_max(seen, int(np.ceil(shift * (high - low))) + 1, from_right)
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
    lost = cv2.dilate(shadow.view(np.uint8), window,
                      anchor=(0, 0) if from_right else (edge_px, 0)).view(bool)
    if near_px:  # the near pixel of each pair (its column in far's, from the left) and
        #          near_px - 1 more beyond it
        near = cv2.dilate(far.view(np.uint8), np.ones((1, near_px), np.uint8),
                          anchor=(near_px - 1, 0) if from_right else (0, 0)).view(bool)
        if from_right:
            lost[:, 1:] |= near
        else:
            lost[:, :-1] |= near
    return lost
