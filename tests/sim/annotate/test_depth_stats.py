"""The depth measurements: hand-counted bands, depth levels, missing depth by luminance."""

from __future__ import annotations

import numpy as np

from sim.annotate.depth_stats import inverse_depth_step, missing_bands, missing_by_luminance

# one row: a 3-px band (near on the left), a 1-px hole on one surface (no discontinuity), a
# 2-px band (near on the right), a jump without a band, missing pixels at the border
ROW = [1.0, 1.0, 0, 0, 0, 2.0, 2.0, 0, 2.0, 2.01, 0, 0, 1.0, 1.0, 1.5, 1.5, 0, 0]


def test_bands_of_a_hand_made_row():
    depth = np.array([ROW, ROW[::-1]], np.float32)
    bands = missing_bands(depth)
    assert bands.discontinuities == 6 and bands.count == 4
    assert bands.fraction_banded == 4 / 6
    first = bands.row == 0
    np.testing.assert_array_equal(bands.width[first], [3, 2])
    np.testing.assert_array_equal(bands.col[first], [2, 10])
    np.testing.assert_array_equal(bands.near_left[first], [True, False])
    np.testing.assert_allclose(bands.z_near[first], [1.0, 1.0])
    np.testing.assert_allclose(bands.z_far[first], [2.0, 2.01])
    np.testing.assert_array_equal(bands.near_left[~first], [True, False])  # mirrored row
    np.testing.assert_array_equal(np.flatnonzero(bands.mask()[0]), [2, 3, 4, 10, 11])
    np.testing.assert_allclose(bands.inverse_depth_gap()[:1], [0.5])
    assert bands.median_width == 2.5


def test_the_inverse_depth_step_of_quantised_depths():
    step = 0.0029
    levels = np.random.default_rng(0).integers(round(1 / (3 * step)), round(1 / step), 20000)
    depth = (1.0 / (levels * step)).astype(np.float32).reshape(100, 200)
    assert abs(inverse_depth_step(depth) - step) < 0.02 * step
    smooth = np.random.default_rng(1).uniform(1.0, 3.0, (20, 50)).astype(np.float32)
    assert inverse_depth_step(smooth) != inverse_depth_step(depth)


def test_missing_by_luminance():
    depth = np.ones((10, 20), np.float32)
    depth[:, :5] = 0  # half the dark pixels miss
    colour = np.full((10, 20, 3), 200, np.uint8)
    colour[:, :10] = 10
    stats = missing_by_luminance(depth, colour, np.array([0, 64, 256]))
    np.testing.assert_array_equal(stats.pixels, [100, 100])
    np.testing.assert_allclose(stats.missing, [0.5, 0.0])
    exclude = np.zeros_like(depth, bool)
    exclude[:, :5] = True
    assert missing_by_luminance(depth, colour, np.array([0, 64, 256]), exclude).missing[0] == 0
