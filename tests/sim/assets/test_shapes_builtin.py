"""The built-in objects keep their shapes whichever supported manifold3d builds them:
every build recorded in tests/data/builtin_shapes (scripts/record_builtin_shapes.py, one file
per manifold3d release: 3.5.5 and 4.0.0) has the volume, area and surface of the build at hand.
4.0 dropped the fill-rule argument and reads contours by the positive rule, which would drop
the clamps' mirrored polygons (165 -> 125 cm3) and shrink the scissors (30.8 -> 27.1 cm3);
it also triangulates differently, so sampled model points differ while the surface does not."""

from __future__ import annotations

import numpy as np
import pytest

from sim.assets import load_catalog
from sim.core.geometry import surface_distance
from tests.helpers import TEST_DATA

RECORDS = sorted((TEST_DATA / "builtin_shapes").glob("manifold3d-*.npz"))
SURFACE_M = 2e-4  # the bound: surfaces within 0.2 mm


@pytest.fixture(scope="module")
def catalog():
    return load_catalog(None)


def test_both_majors_are_recorded():
    majors = {p.stem.split("-")[1].split(".")[0] for p in RECORDS}
    assert {"3", "4"} <= majors


@pytest.mark.parametrize("record", RECORDS, ids=lambda p: p.stem)
def test_every_builtin_has_the_recorded_volume_area_and_surface(catalog, record):
    data = np.load(record)
    for name in catalog.names:
        mesh = catalog.get(name).mesh
        assert mesh.volume == pytest.approx(float(data[f"{name}/volume_m3"]), rel=1e-4), name
        assert mesh.area == pytest.approx(float(data[f"{name}/area_m2"]), rel=1e-3), name
        off = surface_distance(mesh.vertices, mesh.faces, data[f"{name}/surface_points"])
        assert off.max() <= SURFACE_M, f"{name}: {1000 * off.max():.3f} mm off"


def test_the_clamps_keep_their_mirrored_halves(catalog):
    """The volumes the non-zero fill rule gives (the positive rule's are 125 and 210 cm3)."""
    assert catalog.get("large_clamp").mesh.volume * 1e6 == pytest.approx(165.4, abs=0.5)
    assert catalog.get("clamp").mesh.volume * 1e6 == pytest.approx(281.8, abs=0.5)
    assert catalog.get("scissors").mesh.volume * 1e6 == pytest.approx(30.8, abs=0.1)


def test_surface_distance_is_exact_against_brute_force(catalog):
    """sim.core.geometry.surface_distance against the minimum over every face, computed
    independently (closest point by barycentric projection, clamped to the triangle by
    sampling it densely), for points near and far from the surface."""
    mesh = catalog.get("banana").mesh
    rng = np.random.default_rng(0)
    scale = np.where(np.arange(40) < 20, 0.002, 0.02)[:, None]  # near and far
    points = mesh.vertices[rng.choice(len(mesh.vertices), 40)] + rng.normal(size=(40, 3)) * scale
    tri = mesh.vertices[mesh.faces]
    # a dense barycentric grid on every triangle: distances to it bound the true ones from
    # above, within the grid's spacing
    s, t = np.meshgrid(np.linspace(0, 1, 41), np.linspace(0, 1, 41))
    keep = s + t <= 1
    w = np.stack([1 - s[keep] - t[keep], s[keep], t[keep]], axis=1)  # (G, 3)
    grid = np.einsum("gk,fkd->fgd", w, tri).reshape(-1, 3)
    from scipy.spatial import cKDTree

    dense = cKDTree(grid).query(points)[0]
    spacing = np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1).max() / 40
    exact = surface_distance(mesh.vertices, mesh.faces, points)
    assert np.all(exact <= dense + 1e-12)
    assert np.all(dense - exact <= spacing)


def test_surface_distance_checks_shapes():
    with pytest.raises(ValueError, match="points: expected"):
        surface_distance(np.zeros((3, 3)), np.array([[0, 1, 2]]), np.zeros((4, 2)))
