"""The structured-light model: shadow bands of the width the baselines give, on the right
side, the near surface's border the left viewpoint's bands take, quantised levels,
dark-surface holes, correlated axial noise, seeded, float32."""

from __future__ import annotations

import numpy as np
import pytest

from sim.annotate.depth_stats import missing_bands
from sim.annotate.structured_light import StructuredLight, axial_noise, covered, running_max
from sim.core.camera import Intrinsics

K = Intrinsics.ycbv()


def step_edge(z_near: float = 1.0, z_far: float = 2.0) -> np.ndarray:
    """(48, 640) float32: a far plane with a near strip over columns 300-399."""
    z = np.full((48, 640), z_far, np.float32)
    z[:, 300:400] = z_near
    return z


@pytest.mark.parametrize("z_near, z_far", [(1.0, 2.0), (0.7, 1.1)])
def test_a_step_edge_gets_a_band_of_the_baselines_width_on_each_side(z_near, z_far):
    model = StructuredLight(outline_missing=0.0, near_px=0)  # the shadows alone
    out = model.apply(step_edge(z_near, z_far), K, np.random.default_rng(0))
    bands = missing_bands(out)
    gap = 1 / z_near - 1 / z_far
    left = bands.width[~bands.near_left]  # left of the strip: cast from the right viewpoint
    right = bands.width[bands.near_left]
    assert len(left) == len(right) == 48
    assert np.all(np.abs(left - (K.fx * model.baseline_right_m * gap + model.edge_px)) <= 1)
    assert np.all(np.abs(right - (K.fx * model.baseline_left_m * gap + model.edge_px)) <= 1)
    assert np.all(bands.col[~bands.near_left] + left == 300)  # it ends at the near strip
    assert np.all(bands.col[bands.near_left] == 400)


def test_the_left_viewpoints_bands_take_the_near_surfaces_right_border():
    model = StructuredLight()
    lost = model.shadows(step_edge(), step_edge() > 0, K.fx)
    assert np.all(lost[:, 400 - model.near_px:400]) and not lost[:, 301:400 - model.near_px].any()
    width = int(K.fx * model.baseline_left_m * 0.5) + model.edge_px  # and the far side's band
    assert np.all(np.abs(lost[:, 400:].sum(axis=1) - width) <= 1)
    assert lost[:, 300].sum() == 0  # the strip's left border keeps its depth


def test_one_viewpoint_shadows_one_side_only():
    model = StructuredLight(baseline_left_m=0.0, edge_px=0, edge_jump_m=np.inf)
    lost = model.shadows(step_edge(), step_edge() > 0, K.fx)
    assert lost[:, 400:].sum() == 0
    width = K.fx * model.baseline_right_m * 0.5
    assert np.all(np.abs(lost[:, :300].sum(axis=1) - width) <= 1)


def test_a_jump_whose_shadow_is_under_a_pixel_still_gets_a_band():
    model = StructuredLight(near_px=0)
    z = step_edge(1.0, 1.04)  # the shadows: 1.2 px on the left of the strip, 0.8 px right
    lost = model.shadows(z, z > 0, K.fx)
    assert np.all(lost[:, 400:].sum(axis=1) == 1 + model.edge_px)
    assert np.all(lost[:, :300].sum(axis=1) == 1 + model.edge_px)
    assert not model.shadows(step_edge(1.0, 1.02), z > 0, K.fx).any()  # under edge_jump_m


def test_background_without_depth_shadows_nothing():
    z = np.full((8, 640), 2.0, np.float32)
    z[:, 300:400] = 0.0
    out = StructuredLight(outline_missing=0.0).apply(z, K, np.random.default_rng(0))
    np.testing.assert_array_equal(out == 0, z == 0)


def test_outlines_lose_depth_on_both_sides_in_patches():
    z = step_edge(1.0, 1.5)
    near = np.zeros(z.shape, bool)
    for edge in (300, 400):  # the columns within outline_px of each jump, both sides
        near[:, edge - 3:edge + 3] = True
    every = StructuredLight(outline_px=3, outline_missing=1.0).outline(z)
    np.testing.assert_array_equal(every, near)
    some = StructuredLight(outline_px=3, outline_missing=0.5, patch_px=4).outline(z)
    assert not (some & ~near).any() and 0.35 < some[near].mean() < 0.65
    # patches: a dropped pixel's right neighbour is dropped far more often than half the time
    pairs = some[:, :-1] & near[:, 1:] & near[:, :-1]
    assert (some[:, 1:] & pairs).sum() / pairs.sum() > 0.7
    # the default's threshold 0.8 on the enlarged field drops about 0.94 of the zone
    stripes = np.where(np.arange(640) // 8 % 2 == 0, 1.0, 1.5).astype(np.float32)
    z = np.repeat(stripes[None], 480, axis=0)  # every column within 2 px of a jump or not
    zone = np.abs(np.arange(640) % 8 - 3.5) > 1.5  # the 2 columns either side of each jump
    zone[:2] = zone[-2:] = False
    drops = StructuredLight().outline(z)
    assert not drops[:, ~zone].any() and 0.9 < drops[:, zone].mean() < 0.97


def test_depth_too_near_for_the_shadow_rule_is_refused():
    z = step_edge(0.0005, 2.0)
    with pytest.raises(ValueError, match="too near for 640 columns"):
        StructuredLight().shadows(z, z > 0, K.fx)


def test_depths_take_only_the_quantised_levels():
    model = StructuredLight()
    z = np.linspace(0.5, 3.0, 640 * 8, dtype=np.float32).reshape(8, 640)
    out = model.apply(z, K, np.random.default_rng(1))
    k = 1.0 / (out[out > 0].astype(np.float64) * model.inverse_depth_step)
    assert np.abs(k - np.round(k)).max() < 1e-3
    step = model.inverse_depth_step  # the levels of 0.45 to 3.1 m (noise included), no others
    assert len(np.unique(out[out > 0])) <= 1 / (0.45 * step) - 1 / (3.1 * step) < 0.2 * out.size


def test_axial_noise_keeps_its_spread_under_quantisation():
    out = StructuredLight().apply(np.full((200, 640), 1.0, np.float32), K,
                                  np.random.default_rng(2))
    sigma = 0.0012 + 0.0019 * 0.6 ** 2  # 1.9 mm at 1 m; quantised to 2.9 mm levels
    assert abs(out.mean() - 1.0) < 5e-4
    assert sigma < out.std() < 1.3 * sigma


def test_a_dark_patch_loses_depth_in_cells_and_a_bright_one_keeps_it():
    model = StructuredLight()
    z = np.full((480, 640), 1.0, np.float32)
    colour = np.full((480, 640, 3), 255, np.uint8)
    colour[:, :320] = 0
    out = model.apply(z, K, np.random.default_rng(3), colour)
    dark = out[:, :320] == 0  # 120 x 80 cells of 4 x 4, each lost with p = dark_missing
    assert abs(dark.mean() - model.dark_missing) < 0.02
    cells = dark.reshape(120, 4, 80, 4)
    assert np.all(cells.all(axis=(1, 3)) == cells.any(axis=(1, 3)))  # whole cells
    assert (out[:, 320:] == 0).sum() == 0
    assert (model.apply(z, K, np.random.default_rng(3)) == 0).sum() == 0  # no colour: no holes


def test_seeded_and_float32():
    z = step_edge()
    colour = np.random.default_rng(0).integers(0, 60, (*z.shape, 3), dtype=np.uint8)
    a = StructuredLight().apply(z, K, np.random.default_rng(5), colour)
    b = StructuredLight().apply(z, K, np.random.default_rng(5), colour)
    c = StructuredLight().apply(z, K, np.random.default_rng(6), colour)
    assert a.dtype == np.float32 and a.shape == z.shape
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_the_axial_noise_has_the_models_spread_and_is_correlated_over_neighbours():
    import cv2

    z = np.full((480, 640), 1.0, np.float32)
    z[:, 320:] = 2.0
    cv2.setRNGSeed(0)
    n = axial_noise(z)
    assert n.dtype == np.float32 and n.shape == z.shape
    inner = n[1:-1, 1:319], n[1:-1, 321:-1]  # the outermost rows and columns left out
    for part, depth in zip(inner, (1.0, 2.0)):
        sigma = 0.0012 + 0.0019 * (depth - 0.4) ** 2
        assert abs(part.std() / sigma - 1) < 0.02 and abs(part.mean()) < 0.02 * sigma
        # stationary: the pixels at each of the four places in a 2 x 2 block spread alike
        for dv, du in ((0, 0), (0, 1), (1, 0), (1, 1)):
            assert abs(part[dv::2, du::2].std() / sigma - 1) < 0.03
    lag = [np.corrcoef(inner[0][:, :-k].ravel(), inner[0][:, k:].ravel())[0, 1] for k in (1, 4)]
    assert lag[0] > 0.5 and abs(lag[1]) < 0.05  # neighbours share draws; 4 px apart none


def brute_force_shadows(z: np.ndarray, model: StructuredLight, fx: float) -> np.ndarray:
    """The rule pixel by pixel, without margins: u is lost where a valid pixel u'' sees it
    covered from either viewpoint (u'' - fx b_r / z'' <= u - fx b_r / z_u for u'' > u, or
    u'' + fx b_l / z'' >= u + fx b_l / z_u for u'' < u)."""
    h, w = z.shape
    lost = np.zeros(z.shape, bool)
    right, left = fx * model.baseline_right_m, fx * model.baseline_left_m
    for v in range(h):
        for u in range(w):
            if z[v, u] <= 0:
                continue
            for o in range(w):
                if z[v, o] <= 0 or o == u:
                    continue
                if o > u and o - right / z[v, o] <= u - right / z[v, u]:
                    lost[v, u] = True
                if o < u and o + left / z[v, o] >= u + left / z[v, u]:
                    lost[v, u] = True
    return lost


def test_the_vectorised_shadows_are_the_rule_pixel_by_pixel():
    rng = np.random.default_rng(4)
    z = np.repeat(rng.uniform(0.4, 2.5, (6, 12)), 8, axis=1).astype(np.float32)  # steps
    z[rng.random(z.shape) < 0.1] = 0  # background here and there
    model = StructuredLight(edge_px=0, near_px=0, edge_jump_m=np.inf)
    np.testing.assert_array_equal(model.shadows(z, z > 0, K.fx),
                                  brute_force_shadows(z, model, K.fx))


def test_running_max_is_numpys_accumulate():
    values = np.random.default_rng(0).normal(size=(5, 300)).astype(np.float32)
    np.testing.assert_array_equal(running_max(values, 300), np.maximum.accumulate(values, 1))
    window = running_max(values, 3)  # at least the 3 columns up to each, none after it
    for lag in range(3):
        assert np.all(window[:, 2:] >= values[:, 2 - lag:300 - lag])
    assert np.all(window <= np.maximum.accumulate(values, 1))


def test_the_right_viewpoint_is_the_left_rule_on_mirrored_rows_bit_for_bit():
    rng = np.random.default_rng(7)
    z = np.repeat(rng.uniform(0.45, 2.5, (40, 20)), 32, axis=1).astype(np.float32)
    z += rng.normal(0, 0.002, z.shape).astype(np.float32)  # ties broken unevenly
    z[rng.random(z.shape) < 0.05] = 0
    model = StructuredLight()
    valid = z > 0
    inv = np.reciprocal(z, where=valid, out=np.full_like(z, -np.inf))

    def far(z, valid):  # the far side of each pair beyond the jump, looking from the left
        return (z[:, 1:] - z[:, :-1] > np.float32(model.edge_jump_m)) & valid[:, :-1]

    shift = K.fx * model.baseline_right_m
    mirrored = covered(inv[:, ::-1].copy(), valid[:, ::-1].copy(),
                       far(z[:, ::-1].copy(), valid[:, ::-1]), shift, 3, 5)
    far_left = far(z[:, ::-1].copy(), valid[:, ::-1])[:, ::-1]
    right = covered(inv, valid, far_left, shift, 3, 5, from_right=True)
    np.testing.assert_array_equal(right, mirrored[:, ::-1])
    assert right.any() and not np.array_equal(right, covered(inv, valid, far(z, valid), shift,
                                                             3, 5))
    # and shadows() finds the pairs on the left as the mirrored rule does
    left_only = StructuredLight(baseline_left_m=1e-9, edge_px=3, near_px=0)
    lost = left_only.shadows(z, valid, K.fx)
    np.testing.assert_array_equal(lost, covered(inv, valid, far_left, shift, 3, from_right=True)
                                  | covered(inv, valid, far(z, valid), K.fx * 1e-9, 3))


def test_running_max_from_the_right_is_the_mirrored_accumulate():
    values = np.random.default_rng(1).normal(size=(5, 300)).astype(np.float32)
    np.testing.assert_array_equal(running_max(values, 300, from_right=True),
                                  np.maximum.accumulate(values[:, ::-1], 1)[:, ::-1])
