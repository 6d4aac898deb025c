"""Scenes as records and back: a rebuilt scene renders the view the generator rendered."""

from __future__ import annotations

import numpy as np

from sim.annotate.views import render_scene_views
from sim.assets import load_catalog
from sim.core.camera import Intrinsics
from sim.dataset.scene_file import decode_lines, encode_lines
from sim.generate.scene_records import MadeFrame, SceneRecorder, scene_from_record
from sim.scene.clutter import SceneConfig, build_scene


def test_a_scene_rebuilt_from_its_record_renders_the_same_view():
    catalog = load_catalog(None)
    scene = build_scene(catalog, SceneConfig(distractors=(2, 2), support="bin"),
                        np.random.default_rng(4))
    T = np.eye(4)
    T[:3, 3] = scene.target_centre + [0.0, 0.0, 0.6]
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking down
    K = Intrinsics.ycbv(1)
    (view,) = render_scene_views(scene, [T], K)
    recorder = SceneRecorder(shard=3, first_frame=600)
    recorder.add(0, MadeFrame(scene, "ycbv1", view))
    (record,) = decode_lines(encode_lines(recorder.records()))
    assert record.shard == 3 and record.views[0].frame == 600
    assert set(recorder.models()) == set(record.names)
    rebuilt = scene_from_record(record, catalog)
    assert [a.name for a in rebuilt.objects] == [a.name for a in scene.objects]
    assert rebuilt.left_bin == scene.left_bin and rebuilt.kind == scene.kind
    (again,) = render_scene_views(rebuilt, [record.views[0].T_world_cam], K)
    np.testing.assert_array_equal(again.instance, view.instance)
    np.testing.assert_array_equal(again.depth, view.depth)
    np.testing.assert_array_equal(again.instances["pose"], view.instances["pose"])
