"""studies/08_scan_upper_bounds/thickness_profile.py: a shape's thickness in slices along its
length."""


import numpy as np

from tests.helpers import study_module


def test_thickness_profile_of_a_box_and_a_cone():
    import trimesh

    profiles = study_module("thickness_profile").profiles

    box, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.2, 0.04, 0.01)), 40000,
                                           seed=0)
    p = profiles(np.asarray(box))
    # a box 10 mm thick: every slice 10 mm thick (to the sampling), centred on y = 0
    assert np.allclose(p["slices"], 10.0, atol=0.2) and np.allclose(p["centreline"], 0, atol=1)
    assert np.allclose(p["-x end"], 10.0, atol=0.3) and len(p["+x end"]) == 6
    # a cone along +x (apex at +x): thinner slice by slice, its apex end thinner than its base
    cone = trimesh.creation.cone(0.03, 0.2)
    cone.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    pts, _ = trimesh.sample.sample_surface(cone, 40000, seed=0)
    p = profiles(np.asarray(pts))
    assert np.all(np.diff(p["slices"]) < 0)
    assert p["+x end"][0] < 5 < 55 < p["-x end"][0]
