"""Offscreen rendering with pyrender (OSMesa by default, EGL selectable).

The platform is ``PYOPENGL_PLATFORM`` (osmesa unless set; ``egl`` on a GPU machine), read when
``sim`` is first imported. One ``Renderer`` owns one OpenGL context and one pyrender scene of
posed meshes. Its passes:

- ``rgb``: flat shading (base colours, fast) or realistic shading (PBR with lights);
- ``instances``: instance index image and z-depth, in one pass (pyrender's SEG flag);
- ``frame``: the flat ``rgb`` and ``instances`` together, in one pass where the platform
  allows (OSMesa: flat colour with the instance id in alpha, and depth), the same arrays as
  the two passes; two passes elsewhere (EGL's antialiased colour);
- ``tiled_silhouettes``: the full, unoccluded silhouettes of up to 24 (mesh, tile) pairs in one
  pass: depth test off, each pair drawn in its own bit of the 24-bit colour with the projection
  of its tile of the 3x canvas, combined with a logical OR (``silhouettes``: all on one tile);
- ``instances_in`` and the silhouette passes with a box: region passes, rasterised inside a
  scissor box and read back for that box only (no depth), into the framebuffer pyrender's whole
  passes use on every platform (EGL has no framebuffer 0).

pyrender's private parts (the shader cache fix, the scissor, the OR mode, region passes, draw
lists) are used only through ``sim/render/pyrender_adapter.py``.

The camera is given as an OpenCV pose and converted to OpenGL here and nowhere else. pyrender
puts pixel centres half a pixel off OpenCV's convention; the principal point is shifted by half
a pixel to match (docs/design.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyrender  # the GL platform was chosen when sim.render was imported (sim/render/__init__.py)
from scipy.spatial.transform import Rotation

from sim.core.camera import Intrinsics, opencv_to_opengl_pose
from sim.render.pyrender_adapter import Offscreen

SILHOUETTE_BITS = 24
SUPPORT_LABEL = 255
Z_NEAR, Z_FAR = 0.05, 20.0


@dataclass(frozen=True)
class Lights:
    """Realistic shading's light draw: key and fill intensities, the colour tint (3) and the
    fill light's tilt off vertical (a (3,) rotation vector, radians)."""

    key: float = 3.0
    fill: float = 1.5
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def draw(cls, rng: np.random.Generator, intensity: float = 3.0) -> Lights:
        """Intensities x0.5 to x1.5, a colour temperature, the fill light up to 40 degrees
        off vertical."""
        key = intensity * rng.uniform(0.5, 1.5)
        fill = intensity / 2 * rng.uniform(0.5, 1.5)
        tint = np.clip(1.0 + rng.uniform(-0.15, 0.15) * np.array([1.0, 0.0, -1.0]), 0, 1)
        tilt = rng.normal(size=3) * np.deg2rad(20)
        return cls(float(key), float(fill), tuple(float(x) for x in tint),
                   tuple(float(x) for x in tilt))

    def to_list(self) -> tuple[float, ...]:
        """8 numbers: key, fill, tint, tilt."""
        return (self.key, self.fill, *self.tint, *self.tilt)

    @classmethod
    def from_list(cls, values: Sequence[float]) -> Lights:
        return cls(values[0], values[1], tuple(values[2:5]), tuple(values[5:8]))


def key_lights(T_world_cam: np.ndarray, lights: Lights = Lights()) -> list:
    """A key light from the camera and a fill light from above (world z), for realistic
    shading: pyrender lights and their poses."""
    fill = np.diag([1.0, -1.0, -1.0])  # pointing down -z: OpenGL lights look along -z
    if any(lights.tilt):
        fill = Rotation.from_rotvec(lights.tilt).as_matrix() @ fill
    above = np.eye(4)
    above[:3, :3] = fill
    return [(pyrender.DirectionalLight(color=np.array(lights.tint), intensity=lights.key),
             opencv_to_opengl_pose(T_world_cam)),
            (pyrender.DirectionalLight(color=np.array(lights.tint), intensity=lights.fill),
             above)]


def to_render_mesh(mesh, smooth: bool = False) -> pyrender.Mesh:
    """A trimesh (with face or vertex colours, or a texture) as a pyrender mesh."""
    return pyrender.Mesh.from_trimesh(mesh, smooth=smooth)


def instance_colours(nodes: Sequence[pyrender.Node], support: Sequence[pyrender.Node]) -> dict:
    """pyrender's segmentation map of an instance pass: red = i + 1 for ``nodes[i]``,
    SUPPORT_LABEL for the support, nothing drawn for other nodes."""
    seg = {n: (i + 1, 0, 0) for i, n in enumerate(nodes)}
    seg.update({n: (SUPPORT_LABEL, 0, 0) for n in support})
    return seg


class Renderer:
    """A scene of posed meshes rendered from OpenCV camera poses at fixed intrinsics."""

    def __init__(self, intrinsics: Intrinsics):
        self.intrinsics = intrinsics
        self._gl = Offscreen(intrinsics.width, intrinsics.height)
        self.scene = pyrender.Scene(bg_color=(0.0, 0.0, 0.0, 1.0), ambient_light=(0.3,) * 3)
        self._camera_node = self.scene.add(self._camera(), pose=np.eye(4))
        self._lights: list[pyrender.Node] = []
        self._projections: dict[tuple[int, int], np.ndarray] = {}

    def close(self) -> None:
        if self._gl is not None:
            self._gl.delete()
            self._gl = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- scene ------------------------------------------------------------------------------
    def add(self, mesh: pyrender.Mesh, pose_world: np.ndarray) -> pyrender.Node:
        """Add a mesh at a (4, 4) object-to-world pose; returns its node."""
        return self.scene.add(mesh, pose=np.asarray(pose_world, float))

    def remove(self, node: pyrender.Node) -> None:
        self.scene.remove_node(node)

    def set_pose(self, node: pyrender.Node, pose_world: np.ndarray) -> None:
        self.scene.set_pose(node, np.asarray(pose_world, float))

    def set_lights(self, lights: Sequence[tuple[pyrender.Light, np.ndarray]]) -> None:
        """Replace the lights (used by realistic shading only) with (light, world pose) pairs."""
        for node in self._lights:
            self.scene.remove_node(node)
        self._lights = [self.scene.add(light, pose=pose) for light, pose in lights]

    # -- passes -----------------------------------------------------------------------------
    def rgb(self, T_world_cam: np.ndarray, realistic: bool = False,
            background=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(H, W, 3) uint8 colour image; flat shading unless ``realistic``."""
        self._place_camera(T_world_cam)
        self.scene.bg_color = (*background, 1.0)
        flags = pyrender.RenderFlags.NONE if realistic else pyrender.RenderFlags.FLAT
        colour, _ = self._gl.render_full(self.scene, flags, channels=3, depth=False)
        return np.ascontiguousarray(colour)

    def instances(self, T_world_cam: np.ndarray, nodes: Sequence[pyrender.Node],
                  support: Sequence[pyrender.Node] = ()) -> tuple[np.ndarray, np.ndarray]:
        """Instance image and z-depth in one pass.

        Returns
        -------
        instance : (H, W) uint8, 0 = background, i + 1 for ``nodes[i]``, 255 for ``support``.
        depth : (H, W) float32, z-depth in metres, 0 where nothing was drawn.
        """
        if len(nodes) >= SUPPORT_LABEL:
            raise ValueError(f"at most {SUPPORT_LABEL - 1} instances per frame, got {len(nodes)}")
        self._place_camera(T_world_cam)
        colour, depth = self._gl.render_full(self.scene, pyrender.RenderFlags.SEG,
                                             instance_colours(nodes, support), channels=1)
        return np.ascontiguousarray(colour[:, :, 0]), np.ascontiguousarray(depth)

    def frame(self, T_world_cam: np.ndarray, nodes: Sequence[pyrender.Node],
              support: Sequence[pyrender.Node] = (), background=(0.0, 0.0, 0.0)
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The flat ``rgb`` and ``instances`` of a view: the same three arrays, from one pass
        where the platform and the scene allow (``Offscreen.can_combine``: OSMesa, every mesh
        of the scene among ``nodes`` and ``support``), else from the two passes.

        Returns
        -------
        rgb : (H, W, 3) uint8.  instance : (H, W) uint8.  depth : (H, W) float32 metres.
        """
        if len(nodes) >= SUPPORT_LABEL:
            raise ValueError(f"at most {SUPPORT_LABEL - 1} instances per frame, got {len(nodes)}")
        ids = {n: c[0] for n, c in instance_colours(nodes, support).items()}
        if not self._gl.can_combine(self.scene, ids):
            colour = self.rgb(T_world_cam, background=background)
            return (colour, *self.instances(T_world_cam, nodes, support))
        self._place_camera(T_world_cam)
        self.scene.bg_color = (*background, 1.0)
        return self._gl.render_combined(self.scene, ids)

    def instances_in(self, T_world_cam: np.ndarray, nodes: Sequence[pyrender.Node],
                     support: Sequence[pyrender.Node], box: tuple[int, int, int, int]
                     ) -> np.ndarray:
        """The (h, w) uint8 crop ``box`` = (x, y, w, h) of ``instances``' instance image,
        rasterised and read back for that box only (no depth): the same pixels, a fraction of
        the cost, for occlusion control's repeated measurements."""
        self._place_camera(T_world_cam)
        crop = self._gl.render_region(self.scene, pyrender.RenderFlags.SEG,
                                      instance_colours(nodes, support), box, channels=1)
        return np.ascontiguousarray(crop[:, :, 0])

    def silhouettes(self, T_world_cam: np.ndarray, nodes: Sequence[pyrender.Node],
                    tile: tuple[int, int] = (0, 0),
                    box: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """Full silhouettes of up to 24 meshes, each alone, in one pass, all on one tile
        (``tiled_silhouettes`` with that tile for every mesh).

        Returns
        -------
        bits : (h, w) uint32 (the box; (H, W) without one), bit i set where ``nodes[i]``
            covers the pixel.
        """
        return self.tiled_silhouettes(T_world_cam, [(node, tile) for node in nodes], box)

    def tiled_silhouettes(self, T_world_cam: np.ndarray,
                          draws: Sequence[tuple[pyrender.Node, tuple[int, int]]],
                          box: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """Full silhouettes of up to 24 (mesh, tile) pairs, each alone, in one pass.

        A tile (tx, ty) is the image-sized tile tx widths right and ty heights down of the
        image (same pixel grid), for silhouettes that extend past the border: pair i is drawn
        with its tile's projection, onto the tile's pixels, which every tile maps to the same
        (H, W) frame. A mesh may come in several pairs. ``box`` = (x, y, w, h) in those
        pixels rasterises and reads back that crop only (the same pixels as the crop of the
        whole tile); the whole tile when None.

        Returns
        -------
        bits : (h, w) uint32 (the box; (H, W) without one), bit i set where pair i's mesh
            covers the pixel of pair i's tile.
        """
        if len(draws) > SILHOUETTE_BITS:
            raise ValueError(f"at most {SILHOUETTE_BITS} silhouettes per pass, got {len(draws)}")
        k = self.intrinsics
        self._place_camera(T_world_cam)
        gl_draws = [(node, ((1 << i) & 255, (1 << i >> 8) & 255, (1 << i >> 16) & 255),
                     self._projection(tile)) for i, (node, tile) in enumerate(draws)]
        channels = 1 if len(draws) <= 8 else 4  # red only, or rgba read as one uint32
        colour = self._gl.render_union(self.scene, gl_draws, box or (0, 0, k.width, k.height),
                                       channels)
        if channels == 1:
            return colour[:, :, 0].astype(np.uint32)
        return colour.view("<u4")[:, :, 0] & 0xFFFFFF  # rgba as little-endian, alpha dropped

    def renderer_name(self) -> str:
        """The OpenGL renderer string (for the manifest)."""
        return self._gl.renderer_name()

    @property
    def platform(self) -> str:
        """The OpenGL platform of this renderer's context ("osmesa" or "egl")."""
        return self._gl.platform_name

    # -- camera -----------------------------------------------------------------------------
    def _camera(self, tile: tuple[int, int] = (0, 0)) -> pyrender.IntrinsicsCamera:
        """pyrender's camera for OpenCV's K, its principal point shifted by half a pixel and,
        for a border tile, by whole images."""
        k = self.intrinsics
        cx, cy = k.cx + 0.5 - tile[0] * k.width, k.cy + 0.5 - tile[1] * k.height
        return pyrender.IntrinsicsCamera(k.fx, k.fy, cx, cy, znear=Z_NEAR, zfar=Z_FAR)

    def _projection(self, tile: tuple[int, int]) -> np.ndarray:
        """The (4, 4) OpenGL projection of a tile's camera, as pyrender computes it for a whole
        pass (kept: it depends on the intrinsics only)."""
        if tile not in self._projections:
            self._projections[tile] = self._camera(tile).get_projection_matrix(
                self.intrinsics.width, self.intrinsics.height)
        return self._projections[tile]

    def _place_camera(self, T_world_cam: np.ndarray) -> None:
        self.scene.set_pose(self._camera_node, opencv_to_opengl_pose(T_world_cam))
