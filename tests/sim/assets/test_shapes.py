"""Solid modelling (sim/assets/shapes.py): primitives with the volumes worked by hand, a union
that is one watertight coloured mesh centred on its box, and the weld."""

import numpy as np
import pytest

from sim.assets.shapes import Part, assemble, box, cylinder, extrude_xy, weld


def test_primitive_volumes():
    assert box((0.1, 0.2, 0.3)).volume() == pytest.approx(0.006)
    # a 64-gon-ish cylinder: within 1% of pi r^2 h
    assert cylinder(0.05, 0.2).volume() == pytest.approx(np.pi * 0.05**2 * 0.2, rel=0.01)
    # an L-shaped prism, concave: 3 unit squares of 0.1 m, 0.02 m thick (the fill rule matters)
    ell = [(0, 0), (0.2, 0), (0.2, 0.1), (0.1, 0.1), (0.1, 0.2), (0, 0.2)]
    assert extrude_xy(ell, 0.02).volume() == pytest.approx(3 * 0.01 * 0.02)


def test_assemble_unions_two_coloured_boxes():
    red, blue = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    mesh, collision = assemble([Part(box((0.2, 0.1, 0.1)), red),
                                Part(box((0.1, 0.1, 0.1), (0.1, 0, 0)), blue)])
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(0.002 + 0.001 - 0.0005)  # overlap of 0.05 m counted once
    np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0, atol=1e-9)  # centred on its box
    np.testing.assert_allclose(mesh.extents, [0.25, 0.1, 0.1], atol=1e-9)
    colours = {tuple(c[:3]) for c in mesh.visual.face_colors}
    assert colours == {(255, 0, 0), (0, 0, 255)}
    assert len(collision) == 2 and all(c.shape == (8, 3) for c in collision)


def test_weld_merges_near_vertices_and_drops_collapsed_faces():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1e-9, 0, 0]], float)
    faces = np.array([[0, 1, 2], [3, 1, 2], [0, 3, 1]])
    v, f, kept = weld(vertices, faces, 1e-6)
    assert len(v) == 3 and kept.tolist() == [0, 1]
    assert f.tolist() == [[0, 1, 2], [0, 1, 2]]
