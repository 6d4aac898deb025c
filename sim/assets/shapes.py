"""Solid-modelling helpers for the built-in objects: coloured parts, unions, watertight meshes.

Parts are manifold3d solids carrying an RGB colour as vertex properties, so that the colours
survive the boolean union. The union of the parts is the render mesh (watertight by
construction); the convex hull of each part is one collision piece.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import manifold3d as m3
import numpy as np
import trimesh
from scipy.spatial import cKDTree

SEGMENTS = 48  # circular segments of round parts
WELD_DISTANCE = 1e-6  # metres: vertices closer than this are one vertex


@dataclass
class Part:
    """One solid piece of an object: its shape and colour (RGB in [0, 1])."""

    solid: m3.Manifold
    rgb: tuple[float, float, float]


def box(size: Sequence[float], centre: Sequence[float] = (0, 0, 0)) -> m3.Manifold:
    """Axis-aligned box of the given (3,) size in metres, centred at ``centre``."""
    return m3.Manifold.cube(tuple(size), center=True).translate(tuple(centre))


def rounded_box(size: Sequence[float], radius: float, centre=(0, 0, 0)) -> m3.Manifold:
    """Box with rounded edges: the hull of eight spheres inset by ``radius``."""
    half = np.asarray(size) / 2 - radius
    corners = [m3.Manifold.sphere(radius, 16).translate(tuple(half * s)) for s in _signs()]
    return m3.Manifold.batch_hull(corners).translate(tuple(centre))


def cylinder(radius: float, height: float, centre=(0, 0, 0), axis: str = "z",
             radius_top: float | None = None) -> m3.Manifold:
    """Cylinder (or cone frustum) of the given height along ``axis``, centred at ``centre``."""
    c = m3.Manifold.cylinder(height, radius, radius if radius_top is None else radius_top,
                             SEGMENTS, center=True)
    if axis == "x":
        c = c.rotate((0, 90, 0))
    elif axis == "y":
        c = c.rotate((-90, 0, 0))
    return c.translate(tuple(centre))


def revolve(profile: Sequence[Sequence[float]]) -> m3.Manifold:
    """Solid of revolution about z of a closed (r, z) profile polygon."""
    return m3.Manifold.revolve(_cross_section(profile), SEGMENTS)


def extrude_xy(polygon: Sequence[Sequence[float]], thickness: float) -> m3.Manifold:
    """Prism: an (x, y) polygon extruded along z, centred on z = 0."""
    return m3.Manifold.extrude(_cross_section(polygon), thickness).translate((0, 0, -thickness / 2))


def tube(path: np.ndarray, radii: np.ndarray) -> m3.Manifold:
    """Smooth tube along a (P, 3) path with (P,) radii: union of hulls of consecutive spheres."""
    spheres = [m3.Manifold.sphere(float(r), 24).translate(tuple(p)) for p, r in zip(path, radii)]
    links = [m3.Manifold.batch_hull([a, b]) for a, b in zip(spheres[:-1], spheres[1:])]
    return m3.Manifold.batch_boolean(links, m3.OpType.Add)


def assemble(parts: Sequence[Part]) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    """Union the parts into one watertight coloured mesh, centred on its bounding box.

    Returns
    -------
    mesh : trimesh.Trimesh, face colours from the parts, origin at the bounding-box centre.
    collision : list of (V, 3) float arrays, the convex hull vertices of each part (same frame).
    """
    coloured = [p.solid.set_properties(3, _constant(p.rgb)) for p in parts]
    solid = m3.Manifold.batch_boolean(coloured, m3.OpType.Add)
    out = solid.to_mesh()
    props = np.asarray(out.vert_properties, float)
    tris = np.asarray(out.tri_verts, np.int64)
    face_rgb = np.clip(props[tris, 3:6].mean(axis=1), 0, 1)
    rgba = np.hstack([np.round(face_rgb * 255), np.full((len(tris), 1), 255)]).astype(np.uint8)
    # Vertices that differ only in colour are one vertex of the solid: manifold3d lists them.
    same = np.arange(len(props))
    same[np.asarray(out.merge_from_vert, np.int64)] = np.asarray(out.merge_to_vert, np.int64)
    vertices, faces, kept = weld(props[:, :3], same[tris], WELD_DISTANCE)
    mesh = trimesh.Trimesh(vertices, faces, face_colors=rgba[kept], process=False)
    mesh.remove_unreferenced_vertices()
    centre = mesh.bounds.mean(axis=0)
    mesh.apply_translation(-centre)
    collision = [_hull_vertices(p.solid) - centre for p in parts]
    return mesh, collision


def weld(vertices: np.ndarray, faces: np.ndarray, distance: float
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge vertices closer than ``distance`` and drop the faces that collapse.

    Boolean unions can leave vertices nanometres apart; a loader that welds on load (trimesh
    does by default) would otherwise find the mesh open. Returns (V', 3) vertices, (F', 3)
    faces and the (F',) indices of the input faces kept.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = cKDTree(vertices).query_pairs(distance, output_type="ndarray")
    n = len(vertices)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, cluster = connected_components(graph, directed=False)
    faces = cluster[faces]
    kept = np.flatnonzero((faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
                          & (faces[:, 0] != faces[:, 2]))
    first = np.full(cluster.max() + 1, -1)
    first[cluster[::-1]] = np.arange(n)[::-1]  # each cluster keeps its first vertex
    return vertices[first], faces[kept], kept


def _cross_section(polygon: Sequence[Sequence[float]]) -> m3.CrossSection:
    """The polygon read by the non-zero winding rule, under manifold3d 3.x and 4.x alike.

    3.x takes the rule as an argument (``FillRule.NonZero``); 4.0 dropped it, its plain
    constructor applies the positive rule (which drops mirrored, clockwise polygons: the
    clamps would lose a quarter of their volume) and offers ``CrossSection.non_zero``.
    """
    contours = [np.asarray(polygon, float)]
    if hasattr(m3.CrossSection, "non_zero"):  # manifold3d >= 4.0
        return m3.CrossSection.non_zero(contours)
    return m3.CrossSection(contours, m3.FillRule.NonZero)


def _hull_vertices(solid: m3.Manifold) -> np.ndarray:
    verts = np.asarray(solid.hull().to_mesh().vert_properties, float)[:, :3]
    return np.unique(np.round(verts, 9), axis=0)


def _constant(rgb):
    value = np.asarray(rgb, float)

    def set_colour(_pos, _old):
        return value

    return set_colour


def _signs() -> np.ndarray:
    return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
