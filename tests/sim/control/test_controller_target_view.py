"""The controller's view state is complete when measured and agrees with the full render."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.annotate.views import SceneViews
from sim.assets import load_catalog
from sim.control.controller import TargetView
from sim.core.camera import Intrinsics, ViewSampler
from sim.render.renderer import Renderer
from sim.scene.clutter import SceneConfig, build_scene


def test_measured_view_matches_the_rendered_annotation():
    catalog = load_catalog()
    rng = np.random.default_rng(5)
    scene = build_scene(catalog, SceneConfig(distractors=(6, 6)), rng)
    targets = np.flatnonzero(scene.is_target)
    K = Intrinsics.ycbv()
    checked = 0
    with Renderer(K) as renderer:
        views = SceneViews(renderer)
        views.load(scene)
        for _ in range(4):
            T = ViewSampler().sample(rng, scene.target_centre)
            for variant, column in (("inframe", "occlusion"), ("trunc", "occlusion_trunc")):
                view = TargetView.measure(views, T, targets, int(targets[0]), variant)
                full = views.render(T)
                if view is None:
                    assert full.instances["full_px"][targets[0]] == 0
                    continue
                with pytest.raises(dataclasses.FrozenInstanceError):
                    view.natural = None  # complete and fixed once measured
                np.testing.assert_allclose(view.natural, full.instances[column][targets],
                                           atol=1e-6)
                assert view.visible.sum() == full.instances["visible_px"][targets[0]]
                assert view.natural_target == pytest.approx(
                    float(full.instances[column][targets[0]]), abs=1e-6)
                checked += 1
    assert checked >= 4
