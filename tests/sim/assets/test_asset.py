"""Asset and Symmetry (sim/assets/asset.py): sizes, BOP's symmetry fields, the frame hash,
worked on a box by hand."""

import numpy as np
import pytest

from sim.assets.asset import Symmetry
from tests.helpers import box_asset


def test_box_extents_diameter_and_hash():
    box = box_asset((0.1, 0.2, 0.3))
    np.testing.assert_allclose(box.extents, [0.1, 0.2, 0.3])
    assert box.diameter == pytest.approx(np.sqrt(0.1**2 + 0.2**2 + 0.3**2))
    moved = box_asset((0.1, 0.2, 0.3))
    moved.model_points = moved.model_points + 1e-3
    assert box.points_hash() == box_asset((0.1, 0.2, 0.3)).points_hash() != moved.points_hash()


def test_symmetry_kinds_json_and_bop():
    flip = np.diag([1.0, -1.0, -1.0])  # 180 degrees about x
    discrete = Symmetry(np.stack([np.eye(3), flip]))
    continuous = Symmetry(axis=np.array([0.0, 0.0, 1.0]))
    assert (Symmetry().kind, discrete.kind, continuous.kind) == ("none", "discrete",
                                                                "continuous")
    assert discrete.describe() == "discrete (2)" and continuous.describe() == "continuous (z)"
    again = Symmetry.from_json(discrete.to_json())
    np.testing.assert_array_equal(again.discrete, discrete.discrete)
    bop = discrete.to_bop()
    assert bop["symmetries_continuous"] == []
    assert bop["symmetries_discrete"] == [[1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1]]
    assert continuous.to_bop()["symmetries_continuous"] == [
        {"axis": [0.0, 0.0, 1.0], "offset": [0.0, 0.0, 0.0]}]
