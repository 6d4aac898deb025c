"""The renderer: projection, depth, silhouettes, the OSMesa leak."""

from __future__ import annotations

import os

import numpy as np
import psutil
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from sim.annotate.occlusion import count_silhouettes
from sim.core.camera import Intrinsics, look_at
from sim.render.renderer import Renderer, to_render_mesh
from tests.helpers import translation, triangle_soup

K = Intrinsics.ycbv()


@pytest.fixture(scope="module")
def renderer():
    with Renderer(K) as r:
        yield r


@pytest.mark.parametrize("centre", [(0.0, 0.0, 0.7), (0.031, -0.022, 0.6), (-0.12, 0.08, 1.1)])
def test_sphere_projects_where_K_says(renderer, centre):
    radius = 0.01
    sphere = trimesh.creation.icosphere(5, radius)
    node = renderer.add(to_render_mesh(sphere), translation(*centre))
    try:
        instance, depth = renderer.instances(np.eye(4), [node])
    finally:
        renderer.remove(node)
    v, u = np.nonzero(instance == 1)
    expected = K.project(np.array([centre]))[0]
    assert abs(u.mean() - expected[0]) < 0.25 and abs(v.mean() - expected[1]) < 0.25
    pixel = np.round(expected).astype(int)
    assert depth[pixel[1], pixel[0]] == pytest.approx(centre[2] - radius, abs=1e-3)


def test_look_at_puts_the_target_on_the_principal_point():
    T = look_at(np.array([0.5, -0.4, 0.7]), np.array([0.02, 0.03, 0.05]), roll=0.3)
    p_cam = np.linalg.inv(T) @ np.array([0.02, 0.03, 0.05, 1.0])
    np.testing.assert_allclose(K.project(p_cam[None, :3])[0], [K.cx, K.cy], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_silhouette_pass_equals_each_object_rendered_alone(renderer):
    boxes = [trimesh.creation.box((0.1, 0.08, 0.05)), trimesh.creation.icosphere(3, 0.05),
             trimesh.creation.box((0.03, 0.2, 0.03))]
    poses = [translation(0, 0, 0.8), translation(0.03, 0.01, 0.7), translation(-0.02, 0, 0.6)]
    nodes = [renderer.add(to_render_mesh(m), T) for m, T in zip(boxes, poses)]
    try:
        bits = renderer.silhouettes(np.eye(4), nodes)
        for i, node in enumerate(nodes):
            alone, _ = renderer.instances(np.eye(4), [node])  # nodes not in the map are not drawn
            np.testing.assert_array_equal((bits >> i) & 1, alone == 1)
        instance, _ = renderer.instances(np.eye(4), nodes)
        assert np.count_nonzero(instance == 1) < np.count_nonzero(bits & 1)  # box 0 is occluded
    finally:
        for node in nodes:
            renderer.remove(node)


def test_memory_stays_flat_over_300_renders(renderer):
    node = renderer.add(to_render_mesh(trimesh.creation.box((0.1, 0.1, 0.1))),
                        translation(0, 0, 0.8))
    process = psutil.Process()
    try:
        for _ in range(20):  # warm up: shaders compiled once, buffers allocated
            renderer.rgb(np.eye(4))
            renderer.instances(np.eye(4), [node])
        before = process.memory_info().rss
        for _ in range(100):
            renderer.rgb(np.eye(4))
            renderer.instances(np.eye(4), [node])
            renderer.silhouettes(np.eye(4), [node])
        growth = process.memory_info().rss - before
    finally:
        renderer.remove(node)
    assert growth < 30e6, f"resident memory grew by {growth / 1e6:.1f} MB over 300 renders"


def test_renderer_runs_on_the_platform_asked_for(renderer):
    """The EGL run of these tests (tests/sim/render/test_platform_egl.py) really runs under EGL."""
    assert renderer.platform == os.environ["PYOPENGL_PLATFORM"]


def test_instance_crop_equals_the_full_pass_after_a_move(renderer):
    """Occlusion control renders only a box of the instance image: the same pixels as a full
    pass of the scene as it is now (a node is moved first, so a crop that read a stale
    framebuffer, e.g. the last full pass's, would differ)."""
    meshes = [trimesh.creation.box((0.08, 0.05, 0.04)), trimesh.creation.icosphere(3, 0.03)]
    nodes = [renderer.add(to_render_mesh(m), translation(x, 0.01, z))
             for m, x, z in zip(meshes, (-0.02, 0.01), (0.6, 0.5))]
    try:
        before, _ = renderer.instances(np.eye(4), nodes)
        renderer.set_pose(nodes[1], translation(-0.03, 0.02, 0.45))  # now in front of box 0
        boxes = [(0, 0, 640, 480), (250, 180, 140, 90), (301, 77, 123, 211)]
        crops = [renderer.instances_in(np.eye(4), nodes, [], box) for box in boxes]
        after, _ = renderer.instances(np.eye(4), nodes)
        assert np.count_nonzero(before != after) > 1000  # the move changed the image
        for (x, y, w, h), crop in zip(boxes, crops):
            np.testing.assert_array_equal(crop, after[y:y + h, x:x + w])
        assert np.array_equal(renderer.instances(np.eye(4), nodes)[0], after)  # no scissor left
    finally:
        for node in nodes:
            renderer.remove(node)


def reference_silhouettes(renderer, nodes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Today's counts before the crops, rebuilt without boxes: full_px, full_px_trunc and
    bbox_full of each node rendered alone, on each of the 9 image-sized tiles of the 3x canvas,
    every tile whole."""
    full, trunc, bbox = [], [], []
    for node in nodes:
        tiles = {(tx, ty): renderer.silhouettes(np.eye(4), [node], (tx, ty)) == 1
                 for tx in (-1, 0, 1) for ty in (-1, 0, 1)}
        v, u = np.nonzero(tiles[0, 0])
        full.append(len(u))
        trunc.append(sum(np.count_nonzero(t) for t in tiles.values()))
        bbox.append((u.min(), v.min(), u.max() - u.min() + 1, v.max() - v.min() + 1)
                    if len(u) else (-1, -1, 0, 0))
    return np.array(full), np.array(trunc), np.array(bbox)


def test_silhouette_counts_of_truncated_instances_equal_solo_renders(renderer):
    """count_silhouettes (one pass per tile, rasterised in the union of the boxes) gives the
    pixel counts of each object rendered alone on whole tiles, for objects cut by every
    border and corner, one wholly outside the image and three inside. (Whole-tile silhouettes
    equal solo instance passes: test_silhouette_pass_equals_each_object_rendered_alone.)"""
    rng = np.random.default_rng(5)
    W, H = K.width, K.height
    pixels = [(0, 240), (W, 250), (320, 0), (330, H), (0, 0), (W, H), (W + 90, 240),
              (340, 230), (200, 150), (450, 330), (0, H), (W, 0)]  # 12: bits past one byte
    meshes, poses = [], []
    for i, (u, v) in enumerate(pixels):
        mesh = (trimesh.creation.box((0.09, 0.05, 0.04)) if i % 2 else
                trimesh.creation.icosphere(3, 0.035))
        z = 0.7 + 0.02 * i
        T = translation((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z)
        T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        meshes.append(mesh)
        poses.append(T)
    nodes = [renderer.add(to_render_mesh(m), T) for m, T in zip(meshes, poses)]
    try:
        hulls = [np.asarray(m.convex_hull.vertices) @ T[:3, :3].T + T[:3, 3]
                 for m, T in zip(meshes, poses)]
        counts = count_silhouettes(renderer, np.eye(4), nodes, hulls)
        full, trunc, bbox = reference_silhouettes(renderer, nodes)
    finally:
        for node in nodes:
            renderer.remove(node)
    np.testing.assert_array_equal(counts.full_px, full)
    np.testing.assert_array_equal(counts.full_px_trunc, trunc)
    np.testing.assert_array_equal(counts.bbox_full, bbox)
    cut = [0, 1, 2, 3, 4, 5, 6, 10, 11]
    assert np.all(trunc[cut] > full[cut]) and full[6] == 0
    assert np.all(trunc[7:10] == full[7:10]) and np.all(full[7:10] > 0)


def test_region_passes_break_rasterisation_ties_like_whole_passes(renderer):
    """Where an edge passes within rounding of a pixel centre, framebuffer 0 and a framebuffer
    object can disagree (seen under OSMesa: a few pixels in these ten renders, about one
    silhouette in 250 of the benchmark scenes). Region passes draw into the framebuffer of
    whole passes, so silhouettes and crops equal the whole instance pass pixel for pixel."""
    rng = np.random.default_rng(0)
    mesh = to_render_mesh(triangle_soup(4000, rng))
    box = (120, 90, 400, 300)
    x, y, w, h = box
    for _ in range(10):
        node = renderer.add(mesh, translation(*rng.uniform(-0.01, 0.01, 3)))
        try:
            whole = renderer.instances(np.eye(4), [node])[0] == 1
            bits = renderer.silhouettes(np.eye(4), [node])
            bits_in_box = renderer.silhouettes(np.eye(4), [node], box=box)
            crop = renderer.instances_in(np.eye(4), [node], [], box)
        finally:
            renderer.remove(node)
        np.testing.assert_array_equal(bits, whole)
        np.testing.assert_array_equal(bits_in_box, whole[y:y + h, x:x + w])
        np.testing.assert_array_equal(crop == 1, whole[y:y + h, x:x + w])

