"""sim/label/twin.py: an annotated frame's twin rendered where its poses and plane put it."""

import numpy as np
import trimesh

from sim.core.camera import Intrinsics
from sim.label.twin import plane_pose, render_twin
from sim.render.renderer import SUPPORT_LABEL


def test_the_twin_shows_the_mesh_at_its_pose_on_the_fitted_plane():
    K = Intrinsics.ycbv()
    cube = trimesh.creation.box((0.1, 0.1, 0.1))
    pose = np.eye(4)
    pose[:3, 3] = [0.0, 0.0, 1.0]
    plane = {"normal": [0.0, 0.0, -1.0], "offset": -1.2}  # z = 1.2 m, facing the camera
    twin = render_twin(K, [cube], [pose], plane)
    u, v = round(K.cx), round(K.cy)  # the principal point sees the cube's near face
    assert abs(twin.depth[v, u] - 0.95) < 1e-4 and twin.instance[v, u] == 1
    assert abs(twin.depth[5, 5] - 1.2) < 1e-4 and twin.instance[5, 5] == SUPPORT_LABEL
    assert twin.objects[v, u] and twin.support[5, 5] and not twin.objects[5, 5]
    side = 0.1 / 0.95 * K.fx  # the near face's width in pixels
    assert abs(twin.objects[v].sum() - side) <= 2
    assert twin.depth.dtype == np.float32 and twin.colour.shape == (K.height, K.width, 3)


def test_the_slab_pose_puts_its_origin_on_the_plane_nearest_the_point():
    n = np.array([0.0, 0.6, -0.8])
    pose = plane_pose(n, -0.9, np.array([0.1, 0.2, 1.0]))
    assert np.allclose(pose[:3, 2], n) and abs(pose[:3, 3] @ n + 0.9) < 1e-12
    assert np.allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3))
    assert np.allclose(np.cross(pose[:3, 3] - [0.1, 0.2, 1.0], n), 0)  # along the normal
