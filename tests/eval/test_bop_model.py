"""The object as BOP's errors see it: from a BOP models folder (millimetres, models_eval
first) and from one of our assets (the entry sim-export writes)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from eval.bop_model import BOPObject
from learn.data import DataError
from sim.assets import builtin_asset


def write_models(folder, entry: dict) -> None:
    folder.mkdir(parents=True)
    mesh = trimesh.creation.box((100.0, 60.0, 40.0))  # millimetres
    (folder / "obj_000015.ply").write_bytes(mesh.export(file_type="ply", encoding="ascii"))
    (folder / "models_info.json").write_text(json.dumps({"15": entry}))


def test_a_bop_model_in_metres_with_models_eval_first(tmp_path):
    drill = builtin_asset("035_power_drill")
    write_models(tmp_path / "models", {"diameter": 999.0})
    flip = np.diag([-1.0, -1.0, 1.0, 1.0])
    flip[:3, 3] = [0, 0, 10.0]
    write_models(tmp_path / "models_eval", {"diameter": 124.9,
                                            "symmetries_discrete": [flip.ravel().tolist()]})
    obj = BOPObject.of_bop(tmp_path, drill)
    assert obj.obj_id == 15 and obj.diameter == pytest.approx(0.1249)
    assert np.abs(obj.vertices).max(axis=0) == pytest.approx([0.05, 0.03, 0.02])
    R, t = obj.symmetries
    assert len(R) == 2 and np.allclose(t[1], [0, 0, 0.01])


def test_a_bop_model_without_a_diameter_is_refused(tmp_path):
    write_models(tmp_path / "models", {})
    with pytest.raises(DataError, match="no diameter for object 15"):
        BOPObject.of_bop(tmp_path, builtin_asset("035_power_drill"))


def test_one_of_our_objects():
    clamp = builtin_asset("052_extra_large_clamp")
    obj = BOPObject.of_asset(clamp)
    assert obj.obj_id == clamp.class_id
    assert obj.diameter == pytest.approx(clamp.diameter, rel=0.05)
    assert len(obj.symmetries[0]) == len(clamp.symmetry.discrete) > 1
    assert len(obj.vertices) == len(clamp.mesh.vertices)
