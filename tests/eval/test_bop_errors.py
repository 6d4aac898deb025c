"""BOP's pose errors against values worked out by hand: a pure translation, turns about a
symmetry axis, MSPD by pinhole geometry, VSD on planes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eval import bop_errors as be

K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
NO_SYMMETRY = be.symmetry_transformations({})


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def ring(radius: float = 0.05, n: int = 36, height: float = 0.02) -> np.ndarray:
    """Points on two circles about the z axis (a model with continuous symmetry about z)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    circle = np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)])
    return np.vstack([circle, circle + [0, 0, height]])


def test_the_bop19_thresholds():
    assert np.allclose(be.MSSD_THRESHOLDS, np.linspace(0.05, 0.5, 10))
    assert be.MSPD_THRESHOLDS.tolist() == [5, 10, 15, 20, 25, 30, 35, 40, 45, 50]
    assert np.allclose(be.VSD_TAUS, np.linspace(0.05, 0.5, 10))
    assert np.allclose(be.VSD_THRESHOLDS, np.linspace(0.05, 0.5, 10))
    assert be.VSD_DELTA == 0.015


def test_a_pure_translation():
    """Every vertex moves by the translation: MSSD = |d| and re = 0; on a model in a plane
    facing the camera at depth z, a sideways shift d moves every projection by f d / z."""
    pts = np.random.default_rng(0).uniform(-0.05, 0.05, (200, 3))
    R, t = rot_z(0.3), np.array([0.0, 0.0, 1.0])
    d = np.array([0.003, -0.004, 0.0])  # 5 mm
    assert be.mssd(R, t + d, R, t, pts, NO_SYMMETRY) == pytest.approx(0.005)
    assert be.re_deg(R, R) == pytest.approx(0.0, abs=1e-6)
    assert be.te(t + d, t) == pytest.approx(0.005)
    flat = pts * [1, 1, 0]
    assert be.mspd(np.eye(3), t + d, np.eye(3), t, K, flat, NO_SYMMETRY) == pytest.approx(
        500 * 0.005 / 1.0)
    assert not be.spheres_overlap(t + [0.2, 0, 0], t, diameter=0.2)
    assert be.spheres_overlap(t + [0.1, 0, 0], t, diameter=0.2)


def test_re_is_the_angle_of_the_relative_rotation():
    assert be.re_deg(rot_z(math.radians(90)), np.eye(3)) == pytest.approx(90.0)
    assert be.re_deg(rot_z(math.pi), np.eye(3)) == pytest.approx(180.0)


def test_continuous_symmetry_is_discretised_as_the_toolkit_does():
    """ceil(pi / 0.01) = 315 rotations of a full turn, identity first; a discrete element
    doubles them; translations come in millimetres and leave in metres."""
    R, t = be.symmetry_transformations({"symmetries_continuous": [
        {"axis": [0, 0, 1], "offset": [0, 0, 0]}]})
    assert R.shape == (315, 3, 3) and np.allclose(R[0], np.eye(3)) and np.allclose(t, 0)
    assert np.allclose(R[1], rot_z(2 * np.pi / 315))
    flip = np.diag([1.0, -1.0, -1.0, 1.0])
    flip[:3, 3] = [0, 0, 20.0]  # a half turn about x, then 20 mm up z
    R, t = be.symmetry_transformations({"symmetries_discrete": [flip.ravel().tolist()],
                                        "symmetries_continuous": [
                                            {"axis": [0, 0, 2], "offset": [0, 0, 0]}]})
    assert R.shape == (630, 3, 3)
    assert np.allclose(R[315], np.diag([1.0, -1, -1])) and np.allclose(t[315], [0, 0, 0.02])


def test_a_turn_about_the_symmetry_axis_costs_nothing():
    pts, t = ring(), np.array([0.0, 0.0, 0.8])
    sym = be.symmetry_transformations({"symmetries_continuous": [
        {"axis": [0, 0, 1], "offset": [0, 0, 0]}]})
    turned = rot_z(2 * np.pi / 315 * 40)  # on the discretisation's grid
    assert be.mssd(turned, t, np.eye(3), t, pts, sym) == pytest.approx(0.0, abs=1e-9)
    assert be.mspd(turned, t, np.eye(3), t, K, pts, sym) == pytest.approx(0.0, abs=1e-6)
    # off the grid: at most the chord of half a step at the radius, 0.05 m x pi / 315
    half_step = rot_z(2 * np.pi / 315 * 40.5)
    assert be.mssd(half_step, t, np.eye(3), t, pts, sym) <= 0.05 * np.pi / 315 + 1e-9
    # without the symmetry the same turn costs the chord 2 r sin(angle / 2)
    angle = 2 * np.pi / 315 * 40
    assert be.mssd(turned, t, np.eye(3), t, pts, NO_SYMMETRY) == pytest.approx(
        2 * 0.05 * math.sin(angle / 2), rel=1e-3)


def test_a_half_turn_of_a_box_with_its_discrete_symmetry():
    box = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.05, 0.05) for z in (-0.02, 0.02)])
    half = np.diag([-1.0, -1.0, 1.0, 1.0])
    sym = be.symmetry_transformations({"symmetries_discrete": [half.ravel().tolist()]})
    t = np.array([0.0, 0.0, 1.0])
    assert be.mssd(rot_z(np.pi), t, np.eye(3), t, box, sym) == pytest.approx(0.0, abs=1e-12)
    # without it: each corner goes to its opposite through the axis, 2 x sqrt(0.1^2 + 0.05^2)
    assert be.mssd(rot_z(np.pi), t, np.eye(3), t, box, NO_SYMMETRY) == pytest.approx(
        2 * math.hypot(0.1, 0.05))


def test_distance_images_are_ray_lengths():
    depth = np.full((3, 3), 2.0)
    K1 = np.array([[1.0, 0, 1], [0, 1.0, 1], [0, 0, 1]])
    d = be.distance_image(depth, K1)
    assert d[1, 1] == pytest.approx(2.0) and d[0, 0] == pytest.approx(2.0 * math.sqrt(3))


def plane(shape=(40, 40), box=(10, 20, 10, 20), z=1.0) -> np.ndarray:
    """A depth image: a square (rows r0:r1, columns c0:c1) at depth z, 0 elsewhere."""
    d = np.zeros(shape, np.float32)
    r0, r1, c0, c1 = box
    d[r0:r1, c0:c1] = z
    return d


K_CENTRE = np.array([[5000.0, 0, 15], [0, 5000.0, 15], [0, 0, 1]])  # narrow: dist ~ z


def test_vsd_of_a_square_pushed_back_by_a_fraction_of_the_diameter():
    """Same pixels, 2.25 cm deeper, diameter 10 cm: every pixel is off by 0.225 of the
    diameter (distances, not depths: a hair more off the axis), so the error is 1 for
    tau <= 0.2 and 0 above."""
    gt = plane()
    est = plane(z=1.0225)
    errors = be.vsd(gt, est, gt, K_CENTRE, diameter=0.1)
    assert errors.tolist() == [1, 1, 1, 1, 0, 0, 0, 0, 0, 0]


def test_vsd_of_a_square_shifted_sideways_on_a_flat_scene():
    """The object lies flat on a plane, so the scene's depth is the model's everywhere: moved
    5 columns of its 10, the union is 150 pixels, the intersection 50 (at equal distances)."""
    scene = np.full((40, 40), 1.0, np.float32)
    gt, est = plane(), plane(box=(10, 20, 15, 25))
    assert be.vsd(scene, est, gt, K_CENTRE, 0.1) == pytest.approx(np.full(10, 100 / 150))
    assert np.allclose(be.vsd(scene, gt, gt, K_CENTRE, 0.1), 0.0)


def test_vsd_counts_a_pixel_without_scene_depth_as_visible():
    """bop19 mode: where the scene has no depth the model is visible; where the scene is in
    front (by more than delta) it is not."""
    gt = plane()
    scene = np.zeros((40, 40), np.float32)
    assert np.allclose(be.vsd(scene, gt, gt, K_CENTRE, 0.1), 0.0)
    occluder = np.full((40, 40), 0.5, np.float32)  # everything hidden: an empty union
    assert np.allclose(be.vsd(occluder, gt, gt, K_CENTRE, 0.1), 1.0)


def test_sphere_projections_overlap():
    t = np.array([0.0, 0.0, 1.0])
    assert be.sphere_projections_overlap(t, t + [0.05, 0, 0], radius=0.05)
    assert not be.sphere_projections_overlap(t, t + [0.2, 0, 0], radius=0.05)
    assert not be.sphere_projections_overlap(t * 0, t, radius=0.05)


def test_axis_rotation_is_rodrigues():
    assert np.allclose(be.axis_rotation(0.7, [0, 0, 5]), rot_z(0.7))
    assert np.allclose(be.project(np.array([[0.1, 0.2, 2.0]]), K), [[345.0, 290.0]])
