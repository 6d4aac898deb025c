"""pybullet scenes: integrator, settling, determinism."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from sim.assets import load_catalog
from sim.scene.clutter import SceneConfig, bounding_radius, build_scene, drop_poses
from sim.scene.physics import Physics, PhysicsSettings
from tests.helpers import translation


def test_free_fall_matches_the_discrete_integrator():
    settings = PhysicsSettings(linear_damping=0.0, angular_damping=0.0)
    with Physics(settings) as physics:
        body = physics.add_object(load_catalog().get("foam_brick"), translation(0, 0, 10.0))
        n = 240
        physics.step(n)
        z = physics.pose(body)[2, 3]
    dt, g = settings.timestep, settings.gravity
    # semi-implicit Euler: v_k = k g dt, z_n = z_0 + g dt^2 n (n + 1) / 2
    assert z == pytest.approx(10.0 + g * dt**2 * n * (n + 1) / 2, abs=1e-6)
    assert z == pytest.approx(10.0 + 0.5 * g * (n * dt) ** 2, rel=0.01)  # and the analytic one


def lowest_point(asset, pose) -> float:
    return float((asset.mesh.vertices @ pose[:3, :3].T + pose[:3, 3])[:, 2].min())


def test_ten_objects_settle_in_a_bin_without_interpenetrating():
    catalog = load_catalog()
    config = SceneConfig(targets=("drill",), distractors=(9, 9), support="bin")
    scene = build_scene(catalog, config, np.random.default_rng(1))
    assert len(scene.objects) == 10  # (about 1 bin scene in 8 loses an object over a wall)
    assert scene.settle_steps < config.physics.max_steps
    floor = scene.support[0]
    for asset, pose in zip(scene.objects, scene.poses):
        assert lowest_point(asset, pose) > -0.002  # nothing below the support's top face
        assert np.all(np.abs(pose[:2, 3]) < floor.size[:2] / 2)  # inside the bin
    with Physics() as physics:  # the same shapes at the final poses, checked independently
        bodies = [physics.add_object(a, T) for a, T in zip(scene.objects, scene.poses)]
        deepest = max(physics.penetration(a, b) for i, a in enumerate(bodies)
                      for b in bodies[i + 1:])
    assert deepest < 0.002


def test_same_seed_same_scene_other_seed_other_scene():
    catalog = load_catalog()
    config = SceneConfig(distractors=(4, 4))
    a = build_scene(catalog, config, np.random.default_rng(5))
    b = build_scene(catalog, config, np.random.default_rng(5))
    c = build_scene(catalog, config, np.random.default_rng(6))
    assert [x.name for x in a.objects] == [x.name for x in b.objects]
    np.testing.assert_array_equal(a.poses, b.poses)
    assert a.poses.shape != c.poses.shape or not np.allclose(a.poses, c.poses)


def deepest_contact(client: int, bodies: list[int], others: list[int]) -> float:
    """Deepest interpenetration (m) of any body with any other body or support box, from
    pybullet's closest points (negative distance = penetration), not from Physics' own check."""
    deepest = 0.0
    for a in bodies:
        for b in others:
            if a != b:
                pts = pb.getClosestPoints(a, b, 0.0, physicsClientId=client)
                deepest = max([deepest] + [-p[8] for p in pts])
    return deepest


@pytest.mark.parametrize("support", ["table", "bin"])
def test_settled_scenes_do_not_interpenetrate_and_stay_at_rest(support):
    """Every body of a settled 10-object scene, rebuilt on a fresh pybullet client at its
    final pose beside the support, interpenetrates no other body and no support box by more
    than 2 mm, and a further 0.25 s of simulation from rest moves no body by more than 5 mm."""
    catalog = load_catalog()
    config = SceneConfig(distractors=(9, 9), support=support)
    rng = np.random.default_rng(11)
    for _ in range(3):
        scene = build_scene(catalog, config, rng)
        with Physics() as physics:  # its shapes, on a world of its own
            boxes = [physics.add_static_box(b.size, b.centre) for b in scene.support]
            bodies = [physics.add_object(a, T) for a, T in zip(scene.objects, scene.poses)]
            assert deepest_contact(physics.client, bodies, bodies + boxes) < 0.002
            physics.step(round(0.25 / physics.settings.timestep))
            moved = [np.linalg.norm(physics.pose(b)[:3, 3] - T[:3, 3])
                     for b, T in zip(bodies, scene.poses)]
        assert max(moved) < 0.005, [f"{a.name} {1000 * m:.1f} mm"
                                    for a, m in zip(scene.objects, moved)]


def test_ten_objects_settle_within_two_seconds_of_simulated_time():
    """Low drops onto the heap and rolling/spinning resistance: a 10-object scene comes to
    rest (the same rest test) in under 2.5 s of simulated time on average (it took 4.2 s when
    objects were dropped in a column and cans rocked on the spot). Averaged over 30 scenes
    (seeds 3 to 7, six scenes each): the time of one scene is chaotic (1.3 to 4.8 s), so six
    scenes alone gave 2.1 s under manifold3d 3.5.5 and 2.9 s under 4.0.0, whose
    re-triangulated meshes start other trajectories; over these 30, 1.96 +- 0.17 s and
    2.12 +- 0.20 s."""
    catalog = load_catalog()
    config = SceneConfig(distractors=(9, 9))
    seconds = []
    for seed in range(3, 8):
        rng = np.random.default_rng(seed)
        seconds += [build_scene(catalog, config, rng).settle_steps * config.physics.timestep
                    for _ in range(6)]
    assert np.mean(seconds) < 2.5


def test_drop_poses_start_apart_and_low():
    """Start poses: no two bounding spheres closer than the gap, none into the support, and
    each as low as the spheres below allow (resting on the support or on another sphere)."""
    catalog = load_catalog()
    assets = [catalog.get(n) for n in catalog.names[:10]]
    gap, clearance = 0.01, 0.005
    poses = drop_poses(assets, np.array([0.3, 0.3]), np.random.default_rng(0), gap, clearance)
    r = np.array([bounding_radius(a) for a in assets])
    c = poses[:, :3, 3]
    for i in range(len(assets)):
        assert c[i, 2] >= r[i] + clearance - 1e-9
        d = np.linalg.norm(c[:i] - c[i], axis=1) - (r[:i] + r[i] + gap)
        assert np.all(d > -1e-9)
        on_floor = np.isclose(c[i, 2], r[i] + clearance)
        assert on_floor or np.any(np.isclose(d, 0.0, atol=1e-9))  # nothing lower was free
    assert c[:, 2].max() < np.sum(2 * r)  # below a column of the same spheres
