"""Exact per-instance occlusion: visible pixels, full silhouettes, both O variants."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from sim.annotate.depth_noise import DepthNoise
from sim.annotate.occlusion import mask_box, occlusion_factor, projected_outlines, visible_counts
from sim.annotate.views import DEPTH_SCALE, SceneViews, render_scene_views
from sim.assets import load_catalog
from sim.core.camera import Intrinsics, ViewSampler
from sim.render.renderer import Renderer, to_render_mesh
from sim.scene.clutter import SceneConfig, build_scene
from tests.helpers import box_asset, hand_scene, translation, triangle_soup

K = Intrinsics.ycbv()


def test_occlusion_factor_definition():
    np.testing.assert_allclose(occlusion_factor([0, 50, 100, 0], [100, 100, 100, 0]),
                               [1.0, 0.5, 0.0, 1.0])


def test_object_alone_has_no_occlusion():
    scene = hand_scene([box_asset((0.1, 0.06, 0.04))], [translation(0.0, 0.0, 0.8)])
    (view,) = render_scene_views(scene, [np.eye(4)], K)
    t = view.instances
    assert t["visible_px"][0] > 1000
    assert t["visible_px"][0] == t["full_px"][0] == t["full_px_trunc"][0]
    assert t["occlusion"][0] == 0 and t["occlusion_trunc"][0] == 0


def test_half_covered_by_a_thin_plate():
    target = box_asset((0.1, 0.1, 0.05))
    plate = box_asset((0.1, 0.2, 0.002), rgb=(50, 50, 200), name="plate", class_id=31)
    # target centred on the optical axis; the plate's right edge on the axis covers its left half
    scene = hand_scene([target, plate], [translation(0, 0, 0.9), translation(-0.05, 0, 0.6)])
    (view,) = render_scene_views(scene, [np.eye(4)], K)
    assert view.instances["occlusion"][0] == pytest.approx(0.5, abs=0.02)
    assert view.instances["occlusion_trunc"][0] == pytest.approx(0.5, abs=0.02)


def test_truncated_target_in_frame_versus_truncation_aware():
    # a box centred on the right image border: half its silhouette lies outside the image
    z = 0.8
    u_edge = (K.width - 0.5 - K.cx) / K.fx * z
    scene = hand_scene([box_asset((0.1, 0.1, 0.05))], [translation(u_edge, 0.0, z)])
    (view,) = render_scene_views(scene, [np.eye(4)], K)
    t = view.instances
    assert t["occlusion"][0] == 0.0
    assert t["occlusion_trunc"][0] == pytest.approx(0.5, abs=0.02)
    # independent check: the whole silhouette on a canvas three times the size
    big = Intrinsics(K.fx, K.fy, K.cx + K.width, K.cy + K.height, 3 * K.width, 3 * K.height)
    with Renderer(big) as r:
        node = r.add(to_render_mesh(scene.objects[0].mesh), scene.poses[0])
        instance, _ = r.instances(np.eye(4), [node])
    assert t["full_px_trunc"][0] == np.count_nonzero(instance == 1)


@pytest.fixture(scope="module")
def clutter_views():
    catalog = load_catalog()
    rng = np.random.default_rng(2)
    scene = build_scene(catalog, SceneConfig(distractors=(8, 8)), rng)
    sampler = ViewSampler()
    with Renderer(K) as renderer:
        views = SceneViews(renderer)
        views.load(scene)
        return scene, [views.render(sampler.sample(rng, scene.target_centre)) for _ in range(6)]


def test_annotations_agree_with_the_images(clutter_views):
    scene, views = clutter_views
    for view in views:
        t = view.instances
        for i in range(len(scene.objects)):
            mask = view.instance == i + 1
            assert t["visible_px"][i] == np.count_nonzero(mask)
            assert t["visible_px"][i] <= t["full_px"][i] <= t["full_px_trunc"][i]
            if mask.any():
                x, y, w, h = t["bbox_visib"][i]
                assert mask[y:y + h, x:x + w].sum() == mask.sum()
                assert mask[y, x:x + w].any() and mask[y + h - 1, x:x + w].any()
        # poses map object to camera: camera-frame centres in front of the camera
        np.testing.assert_allclose(t["pose"], np.linalg.inv(view.T_world_cam)[None]
                                   @ scene.poses, atol=1e-5)
        np.testing.assert_allclose(t["occlusion"], occlusion_factor(t["visible_px"],
                                                                    t["full_px"]))
    occlusions = np.concatenate([v.instances["occlusion"] for v in views])
    assert ((occlusions > 0.05) & (occlusions < 0.95)).any()  # real clutter occludes


def test_depth_is_z_in_tenths_of_millimetres(clutter_views):
    scene, views = clutter_views
    view = views[0]
    i = int(np.argmax(view.instances["visible_px"]))
    mask = view.instance == i + 1
    z = view.depth[mask] * DEPTH_SCALE
    centre_z = view.instances["pose"][i][2, 3]
    radius = np.linalg.norm(scene.objects[i].extents) / 2
    assert np.all(np.abs(z - centre_z) <= radius + 1e-3)
    assert np.all(view.depth[view.instance == 0] == 0)


def test_depth_noise_is_seeded_and_grows_with_distance():
    noise = DepthNoise()
    flat = np.zeros((480, 640), np.float32)
    flat[:, :320], flat[:, 320:] = 0.6, 1.2
    a = noise.apply(flat, K, np.random.default_rng(0))
    b = noise.apply(flat, K, np.random.default_rng(0))
    np.testing.assert_array_equal(a, b)
    near, far = a[10:-10, 10:300], a[10:-10, 340:-10]
    near, far = near[near > 0] - 0.6, far[far > 0] - 1.2
    assert np.std(near) == pytest.approx(DepthNoise.axial_sigma(0.6), rel=0.1)
    assert np.std(far) == pytest.approx(DepthNoise.axial_sigma(1.2), rel=0.1)
    assert np.all(a[:, 318:322] == 0) or (a[:, 319:321] == 0).mean() > 0.5  # the depth edge


@pytest.mark.parametrize("call, message", [
    (lambda: occlusion_factor(np.zeros((5, 4)), np.zeros((5, 4))),
     "visible_px: expected (*,), got (5, 4)"),
    (lambda: occlusion_factor([1, 2, 3], [4, 5]), "full_px: expected (3,), got (2,)"),
    (lambda: projected_outlines(Intrinsics.ycbv(), [np.ones((8, 3)), np.ones((5, 4))]),
     "hulls_cam[1]: expected (*, 3), got (5, 4)"),
    (lambda: mask_box(np.zeros((2, 3, 4), bool)), "mask: expected (*, *), got (2, 3, 4)"),
    (lambda: visible_counts(np.zeros(10, np.uint8), 2), "instance: expected (*, *), got (10,)"),
])
def test_wrong_shapes_name_the_argument(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert str(err.value) == message


def test_one_pass_of_many_tiles_equals_pyrender_passes_with_the_principal_point_moved():
    """A silhouette pass draws each (mesh, tile) pair with its tile's projection: here one
    mesh (a triangle soup reaching past every border) on all nine tiles, and a second mesh on
    two, in one pass. Each pair's bit equals pyrender's own instance pass of a renderer whose
    principal point is moved by that tile (a K whose principal point is exact in binary, so
    both ways give the same projection to the last bit). Here and not in test_render.py: under
    EGL, closing a renderer ends the display of any other renderer still open."""
    W, H = K.width, K.height
    exact = Intrinsics(K.fx, K.fy, 312.5, 241.25, W, H)
    rng = np.random.default_rng(3)
    soup = triangle_soup(3000, rng)
    soup.vertices *= [1.6, 1.6, 1.0]  # beyond the image on every side at 0.6 m
    sphere = trimesh.creation.icosphere(3, 0.05)
    poses = [np.eye(4), translation(0.2, -0.05, 0.5)]  # the sphere cut by the right border
    tiles = [(tx, ty) for tx in (-1, 0, 1) for ty in (-1, 0, 1)]
    with Renderer(exact) as renderer:
        nodes = [renderer.add(to_render_mesh(m), T) for m, T in zip((soup, sphere), poses)]
        pairs = [(nodes[0], t) for t in tiles] + [(nodes[1], (0, 0)), (nodes[1], (1, 0))]
        bits = renderer.tiled_silhouettes(np.eye(4), pairs)
    for b, (node, (tx, ty)) in enumerate(pairs):
        moved = Intrinsics(exact.fx, exact.fy, exact.cx - tx * W, exact.cy - ty * H, W, H)
        mesh = soup if node is nodes[0] else sphere
        with Renderer(moved) as alone:
            instance, _ = alone.instances(np.eye(4), [alone.add(to_render_mesh(mesh),
                                                                poses[node is nodes[1]])])
        assert np.count_nonzero(instance == 1) > 100, (b, tx, ty)  # every pair covers pixels
        np.testing.assert_array_equal((bits >> b) & 1, instance == 1, err_msg=f"pair {b}")


def test_mask_box_is_the_box_of_the_true_pixels_for_any_layout():
    rng = np.random.default_rng(2)
    for shape in [(1, 1), (1, 7), (7, 1), (2, 2), (40, 3), (3, 40), (37, 51)]:
        for density in (0.0, 0.01, 0.5):
            mask = rng.random(shape) < density
            rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
            expected = (-1, -1, 0, 0) if rows.size == 0 else (
                int(cols[0]) + 5, int(rows[0]) + 9, int(cols[-1] - cols[0] + 1),
                int(rows[-1] - rows[0] + 1))
            for layout in (mask, mask[::-1][::-1], np.asfortranarray(mask), mask.T.T):
                assert mask_box(layout, (5, 9)) == expected
                assert mask_box(layout.astype(np.uint8), (5, 9)) == expected


def test_visible_counts_within_boxes_equal_the_whole_image_search():
    rng = np.random.default_rng(3)
    instance = rng.integers(0, 6, (60, 80)).astype(np.uint8)
    instance[rng.random((60, 80)) < 0.7] = 0
    plain = visible_counts(instance, 7)
    tight = np.array([mask_box(instance == i + 1) for i in range(7)])
    short = tight.copy()
    short[:, 2] = np.maximum(short[:, 2] - 1, 0)  # misses a column: the image is searched
    for within in (tight, short, np.tile([0, 0, 80, 60], (7, 1))):
        counts, boxes = visible_counts(instance, 7, within)
        np.testing.assert_array_equal(counts, plain[0])
        np.testing.assert_array_equal(boxes, plain[1])
    np.testing.assert_array_equal(visible_counts(instance.astype(np.int32), 7)[1], plain[1])
