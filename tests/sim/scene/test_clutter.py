"""Cluttered scenes (sim/scene/clutter.py): in a bin every object rests inside the walls."""

import numpy as np

from sim.assets import load_catalog
from sim.scene.clutter import SceneConfig, SupportBox, build_scene, inside_walls, make_support
from sim.scene.physics import Physics
from tests.helpers import box_asset, translation


def test_inside_walls_by_hand():
    support = make_support("bin", np.random.default_rng(0))
    half = support[0].size[:2] / 2
    box = box_asset((0.04, 0.04, 0.04))
    assert inside_walls(box, translation(0, 0, 0.02), support)
    assert inside_walls(box, translation(half[0] - 0.02, 0, 0.02), support)  # touching
    assert not inside_walls(box, translation(half[0], 0, 0.2), support)  # on the wall
    table = [SupportBox(np.array([0.5, 0.5, 0.03]), np.array([0, 0, -0.015]))]
    assert inside_walls(box, translation(5, 5, 0), table)


def test_every_object_of_many_bin_scenes_is_inside_the_walls():
    """Seeds chosen among the first 300 of studies/11_bin_walls/measure_bin_walls.py where
    objects came to rest over a wall before the check, plus others: each is kept inside or
    removed."""
    catalog = load_catalog()
    config = SceneConfig(support="bin")
    left = 0
    with Physics(config.physics) as physics:
        for k in list(range(20)) + OVER_WALL_SEEDS:
            scene = build_scene(catalog, config, np.random.default_rng([0, k]), physics)
            assert scene.kind == "bin"
            for asset, pose in zip(scene.objects, scene.poses):
                assert inside_walls(asset, pose, scene.support), (k, asset.name)
            left += scene.left_bin
    assert left >= len(OVER_WALL_SEEDS)  # those scenes did lose an object to a wall


#: seeds [0, k] whose bin scene had an object over a wall without the check (measured:
#: `studies/11_bin_walls/measure_bin_walls.py --scenes 300 --without-check`)
OVER_WALL_SEEDS = [30, 33, 137, 147]
