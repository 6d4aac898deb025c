"""The frame's passes: the combined flat colour + instance id + depth pass equals the two
passes it replaces, the lean passes equal pyrender's own, the depth read-back equals
pyrender's conversion."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pytest
import trimesh

from sim.annotate.views import DEPTH_SCALE, depth_units
from sim.core.camera import Intrinsics, look_at
from sim.render.pyrender_adapter import (
    FLAT_IDS_PATCH,
    FastProgram,
    PyrenderInternalsError,
    linear_depth,
    pyrender,
)
from sim.render.renderer import Renderer, instance_colours, to_render_mesh
from tests.helpers import translation, triangle_soup

K = Intrinsics.ycbv()


@pytest.fixture(scope="module")
def renderer():
    with Renderer(K) as r:
        yield r


def coloured(mesh: trimesh.Trimesh, rng: np.random.Generator, alpha: int = 255):
    colours = rng.integers(0, 256, (len(mesh.faces), 4), dtype=np.uint8)
    colours[:, 3] = alpha
    mesh.visual.face_colors = colours
    return mesh


@contextmanager
def clutter(renderer, rng, alpha: int = 255):
    """Ten coloured objects overlapping in view and a floor behind them, as (nodes, support):
    in the renderer while the block runs, removed after."""
    meshes = [coloured(trimesh.creation.icosphere(2, rng.uniform(0.02, 0.05)), rng)
              for _ in range(5)]
    meshes += [coloured(trimesh.creation.box(rng.uniform(0.02, 0.1, 3)), rng) for _ in range(4)]
    meshes.append(coloured(triangle_soup(300, rng), rng, alpha))
    poses = [translation(*rng.uniform([-0.1, -0.08, 0.5], [0.1, 0.08, 0.8])) for _ in meshes]
    poses[-1] = translation(0, 0, 0)
    nodes = [renderer.add(to_render_mesh(m), T) for m, T in zip(meshes, poses)]
    floor = renderer.add(to_render_mesh(coloured(trimesh.creation.box((2, 2, 0.01)), rng)),
                         translation(0, 0, 1.0))
    try:
        yield nodes, [floor]
    finally:
        for node in nodes + [floor]:
            renderer.remove(node)


@contextmanager
def pyrenders_own_loop(renderer):
    """The renderer's passes with pyrender 1.0.1's own forward pass (its loop over the
    scene's nodes, its per-primitive state and uniforms) instead of the adapter's."""
    cls = type(renderer._gl._renderer)
    lean = cls.__dict__["_forward_pass"]
    cls._forward_pass = pyrender.Renderer._forward_pass
    try:
        yield
    finally:
        cls._forward_pass = lean


def two_passes(renderer, T, nodes, support):
    """The flat colour pass and the segmentation pass as pyrender 1.0.1 renders them."""
    renderer._place_camera(T)
    renderer.scene.bg_color = (0.0, 0.0, 0.0, 1.0)
    gl = renderer._gl
    with pyrenders_own_loop(renderer):
        colour, _ = pyrender.OffscreenRenderer.render(gl, renderer.scene,
                                                      pyrender.RenderFlags.FLAT)
        seg, depth = pyrender.OffscreenRenderer.render(gl, renderer.scene,
                                                       pyrender.RenderFlags.SEG,
                                                       instance_colours(nodes, support))
    return colour, seg[:, :, 0], depth


def views(rng, n):
    return [look_at(rng.uniform([-0.3, -0.3, -0.2], [0.3, 0.3, 0.1]),
                    np.array([0.0, 0.0, 0.65]), roll=rng.uniform(-1, 1)) for _ in range(n)]


def test_the_combined_pass_equals_pyrenders_flat_and_segmentation_passes(renderer):
    rng = np.random.default_rng(3)
    with clutter(renderer, rng) as (nodes, support):
        ids = {n: c[0] for n, c in instance_colours(nodes, support).items()}
        # one pass on OSMesa; EGL's flat pass is antialiased, so two passes there
        assert renderer._gl.can_combine(renderer.scene, ids) == (renderer.platform == "osmesa")
        for T in views(rng, 8):
            rgb, instance, depth = two_passes(renderer, T, nodes, support)
            ours = renderer.frame(T, nodes, support)
            assert np.count_nonzero(instance) > 10_000
            np.testing.assert_array_equal(ours[0], rgb)
            np.testing.assert_array_equal(ours[1], instance)
            np.testing.assert_array_equal(ours[2], depth)


def test_the_lean_passes_equal_pyrenders(renderer):
    rng = np.random.default_rng(4)
    with clutter(renderer, rng) as (nodes, support):
        for T in views(rng, 4):
            rgb, instance, depth = two_passes(renderer, T, nodes, support)
            np.testing.assert_array_equal(renderer.rgb(T), rgb)
            ours = renderer.instances(T, nodes, support)
            np.testing.assert_array_equal(ours[0], instance)
            np.testing.assert_array_equal(ours[1], depth)
            bits = renderer.silhouettes(T, nodes[:3])
            for i, node in enumerate(nodes[:3]):
                with pyrenders_own_loop(renderer):
                    alone = renderer.instances(T, [node])[0]
                np.testing.assert_array_equal((bits >> i) & 1, alone == 1)


def test_a_transparent_mesh_takes_the_two_passes(renderer):
    rng = np.random.default_rng(5)
    with clutter(renderer, rng, alpha=128) as (nodes, support):
        ids = {n: c[0] for n, c in instance_colours(nodes, support).items()}
        assert not renderer._gl.can_combine(renderer.scene, ids)
        assert not renderer._gl.can_combine(renderer.scene, {**ids, support[0]: 0})
        T = views(rng, 1)[0]
        rgb, instance, depth = renderer.frame(T, nodes, support)
        np.testing.assert_array_equal(rgb, renderer.rgb(T))
        for ours, theirs in zip((instance, depth), renderer.instances(T, nodes, support)):
            np.testing.assert_array_equal(ours, theirs)


def test_a_node_without_an_id_takes_the_two_passes(renderer):
    rng = np.random.default_rng(6)
    with clutter(renderer, rng) as (nodes, support):
        T = views(rng, 1)[0]
        rgb, instance, depth = renderer.frame(T, nodes[1:], support)  # nodes[0] drawn in rgb
        assert not renderer._gl.can_combine(
            renderer.scene, {n: c[0] for n, c in instance_colours(nodes[1:], support).items()})
        np.testing.assert_array_equal(rgb, renderer.rgb(T))
        np.testing.assert_array_equal(instance, renderer.instances(T, nodes[1:], support)[0])


def pyrender_depth(gl_depth: np.ndarray, z_near: float, z_far: float | None) -> np.ndarray:
    """pyrender-maintained 1.0.1's read_depth_buf conversion, as written there."""
    depth_im = np.flip(gl_depth, axis=0)
    inf_inds = depth_im == 1.0
    depth_im = 2.0 * depth_im - 1.0
    noninf = np.logical_not(inf_inds)
    if z_far is None:
        depth_im[noninf] = 2 * z_near / (1.0 - depth_im[noninf])
    else:
        depth_im[noninf] = ((2.0 * z_near * z_far) /
                            (z_far + z_near - depth_im[noninf] * (z_far - z_near)))
    depth_im[inf_inds] = 0.0
    return depth_im


@pytest.mark.parametrize("z_far", [20.0, 3.0, None])
def test_depth_read_back_is_pyrenders_conversion_bit_for_bit(z_far):
    rng = np.random.default_rng(0)
    gl_depth = rng.random((48, 64), dtype=np.float32)
    gl_depth[rng.random((48, 64)) < 0.3] = 1.0
    gl_depth[0, :4] = [0.0, np.nextafter(np.float32(1), np.float32(0)), 1e-7, 0.5]
    ours = linear_depth(gl_depth.tobytes(), 64, 48, 0.05, z_far)
    assert ours.dtype == np.float32
    np.testing.assert_array_equal(ours, pyrender_depth(gl_depth.copy(), 0.05, z_far))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_depth_units_are_the_rounded_clipped_tenths_of_millimetres(dtype):
    rng = np.random.default_rng(1)
    metres = (rng.random((48, 64)) * 8).astype(dtype)
    metres[0, :3] = [0.0, 0.00005, 0.00015]
    np.testing.assert_array_equal(
        depth_units(metres), np.clip(np.round(metres / DEPTH_SCALE), 0, 65535).astype(np.uint16))


def test_the_combined_shader_edit_fails_loudly_on_another_flat_shader(tmp_path):
    frag = tmp_path / "flat.frag"
    frag.write_text("#version 330 core\nout vec4 frag_color;\nvoid main() { frag_color = "
                    "vec4(1.0); }\n")
    program = FastProgram(str(tmp_path / "flat.vert"), str(frag), frag_patch=FLAT_IDS_PATCH)
    with pytest.raises(PyrenderInternalsError, match="flat.frag"):
        program._load(str(frag))
