"""Measurements of a depth image's sensor artefacts, for fitting and checking sensor models.

- ``missing_bands``: a row scan for runs of missing pixels between two surfaces at different
  depths (the bands a structured-light sensor leaves beside depth discontinuities);
- ``inverse_depth_step``: the spacing of the levels a sensor's depth values take in 1/z (the
  disparity quantisation of a structured-light or stereo sensor);
- ``missing_by_luminance``: the fraction of missing depth against the colour's luminance (the
  holes on dark surfaces).

Depth images are (H, W) z-depth in metres, 0 = no measurement. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JUMP_M = 0.03  # a discontinuity: the depths on either side differ by more than this (metres)
LUMA = np.array([0.299, 0.587, 0.114], np.float32)  # ITU-R BT.601 weights of R, G, B


@dataclass(frozen=True)
class BandStats:
    """The discontinuities of a depth image's rows and the missing bands they carry.

    A discontinuity is a pair of valid pixels of one row, with only missing pixels (or none)
    between them, whose depths differ by more than ``jump`` metres. It carries a band when at
    least one pixel between them is missing. Per band (first axis n):

    row, col : (n,) int, the band's row and its first missing column.
    width : (n,) int, missing pixels in the band.
    z_near, z_far : (n,) float, the depths (metres) of the valid pixels either side.
    near_left : (n,) bool, the near surface is on the band's left (smaller column).
    discontinuities : discontinuities in the image, with and without a band.
    shape : (H, W) of the image.
    """

    row: np.ndarray
    col: np.ndarray
    width: np.ndarray
    z_near: np.ndarray
    z_far: np.ndarray
    near_left: np.ndarray
    discontinuities: int
    shape: tuple[int, int]

    @property
    def count(self) -> int:
        return len(self.width)

    @property
    def fraction_banded(self) -> float:
        """The fraction of discontinuities that carry a band (nan without discontinuities)."""
        return self.count / self.discontinuities if self.discontinuities else float("nan")

    @property
    def median_width(self) -> float:
        """Median band width in pixels (nan without bands)."""
        return float(np.median(self.width)) if self.count else float("nan")

    def inverse_depth_gap(self) -> np.ndarray:
        """(n,) 1/z_near - 1/z_far (1/m): a band's width over fx * baseline, for a shadow."""
        return 1.0 / self.z_near - 1.0 / self.z_far

    def select(self, keep: np.ndarray) -> BandStats:
        """The bands where ``keep`` ((n,) bool) holds; ``discontinuities`` as it is."""
        return BandStats(self.row[keep], self.col[keep], self.width[keep], self.z_near[keep],
                         self.z_far[keep], self.near_left[keep], self.discontinuities,
                         self.shape)

    def mask(self) -> np.ndarray:
        """(H, W) bool: the bands' pixels."""
        h, w = self.shape
        marks = np.zeros(h * w + 1, np.int32)
        start = self.row * w + self.col
        np.add.at(marks, start, 1)
        np.add.at(marks, start + self.width, -1)
        return (np.cumsum(marks[:-1]) > 0).reshape(h, w)


def missing_bands(depth_m: np.ndarray, jump: float = JUMP_M) -> BandStats:
    """Scan each row of (H, W) depth (metres, 0 = missing) for discontinuities and their
    missing bands (``BandStats``). Runs of missing pixels that touch the image border, or lie
    between surfaces less than ``jump`` apart, are neither."""
    h, w = depth_m.shape
    flat = depth_m.reshape(-1)
    valid = np.flatnonzero(flat > 0)
    left, right = valid[:-1], valid[1:]
    keep = left // w == right // w
    left, right = left[keep], right[keep]
    z_left, z_right = flat[left].astype(np.float64), flat[right].astype(np.float64)
    disc = np.abs(z_right - z_left) > jump
    left, right, z_left, z_right = left[disc], right[disc], z_left[disc], z_right[disc]
    gap = right - left - 1
    band = gap > 0
    left, gap, z_left, z_right = left[band], gap[band], z_left[band], z_right[band]
    return BandStats(row=left // w, col=left % w + 1, width=gap,
                     z_near=np.minimum(z_left, z_right), z_far=np.maximum(z_left, z_right),
                     near_left=z_left < z_right, discontinuities=int(disc.sum()),
                     shape=(h, w))


def depth_level_power(depth_m: np.ndarray, steps: np.ndarray, z_range: tuple[float, float]
                      = (1.0, 3.0)) -> np.ndarray:
    """How strongly the depths in ``z_range`` (metres) sit on levels equally spaced in 1/z:
    for each candidate spacing of (S,) ``steps`` (1/m), |mean of exp(2 pi i / (z step))|
    over the pixels, in [0, 1] (0: no such levels, 1: every value on one). (S,) float."""
    values, counts = np.unique(depth_m[(depth_m >= z_range[0]) & (depth_m < z_range[1])],
                               return_counts=True)
    inv = 1.0 / values.astype(np.float64)
    phase = np.exp(2j * np.pi * inv[None, :] / steps[:, None])
    return np.abs(phase @ counts) / max(1, counts.sum())


def inverse_depth_step(depth_m: np.ndarray, steps: np.ndarray | None = None,
                       z_range: tuple[float, float] = (1.0, 3.0)) -> float:
    """The spacing (1/m) of the levels the depths of ``z_range`` take in 1/z: the largest
    candidate of ``steps`` (default 0.0005 to 0.008 1/m) whose ``depth_level_power`` is at
    least half the strongest's (levels spaced s also peak at s / 2, s / 3, ...)."""
    steps = np.linspace(0.0005, 0.008, 3001) if steps is None else steps
    power = depth_level_power(depth_m, steps, z_range)
    peak = (power[1:-1] >= power[:-2]) & (power[1:-1] >= power[2:])
    strong = np.flatnonzero(peak & (power[1:-1] >= 0.5 * power.max())) + 1
    return float(steps[strong.max()])


@dataclass(frozen=True)
class LuminanceStats:
    """Missing depth against the colour's luminance.

    edges : (B + 1,) luminance bin edges (0 to 255 scale).
    pixels : (B,) int, counted pixels per bin.
    missing : (B,) float, the fraction of them without depth (nan in an empty bin).
    """

    edges: np.ndarray
    pixels: np.ndarray
    missing: np.ndarray

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[:-1] + self.edges[1:])


def luminance(colour: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, W) float32 luminance on the 0-255 scale (BT.601 weights)."""
    return colour.astype(np.float32) @ LUMA


def missing_by_luminance(depth_m: np.ndarray, colour: np.ndarray, edges: np.ndarray,
                         exclude: np.ndarray | None = None) -> LuminanceStats:
    """The fraction of missing depth per luminance bin of (H, W, 3) uint8 RGB ``colour``,
    over the pixels not in (H, W) bool ``exclude`` (e.g. the bands' pixels)."""
    keep = np.ones(depth_m.shape, bool) if exclude is None else ~exclude
    lum = luminance(colour)[keep]
    missing = (depth_m[keep] <= 0).astype(np.float64)
    pixels, _ = np.histogram(lum, edges)
    lost, _ = np.histogram(lum, edges, weights=missing)
    with np.errstate(invalid="ignore", divide="ignore"):
        return LuminanceStats(np.asarray(edges, np.float64), pixels, lost / pixels)
