"""The renderer: projection, depth, silhouettes, the OSMesa leak."""

from __future__ import annotations

import numpy as np
import psutil
import pytest
import trimesh

from sim.camera import Intrinsics, look_at
from sim.render import Renderer, to_render_mesh
from tests.helpers import translation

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


def test_instance_crop_equals_the_full_pass(renderer):
    """Occlusion control renders only a box of the instance image: the same pixels."""
    boxes = [trimesh.creation.box((0.08, 0.05, 0.04)), trimesh.creation.icosphere(3, 0.03)]
    nodes = [renderer.add(to_render_mesh(m), translation(x, 0.01, z))
             for m, x, z in zip(boxes, (-0.02, 0.01), (0.6, 0.5))]
    try:
        full, _ = renderer.instances(np.eye(4), nodes)
        for box in [(0, 0, 640, 480), (250, 180, 140, 90), (301, 77, 123, 211)]:
            x, y, w, h = box
            crop = renderer.instances_in(np.eye(4), nodes, [], box)
            assert np.array_equal(crop, full[y:y + h, x:x + w])
        assert np.array_equal(renderer.instances(np.eye(4), nodes)[0], full)  # no scissor left
    finally:
        for node in nodes:
            renderer.remove(node)
