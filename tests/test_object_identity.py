"""Object identity by geometry (issue 11, defect 8): a checkpoint trained on shards is accepted
on their own sim-export, whose points.xyz is text, and refused on another object frame."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from eval.evaluate import check_compatible
from learn.checkpoint import CheckpointError, ObjectIdentity
from sim.assets import load_catalog
from sim.assets.loader import load_ycbv_model
from sim.formats.ycbv_writer import write_models


@pytest.fixture(scope="module")
def drill():
    return load_catalog(None).get("drill")


def trained_on(asset) -> SimpleNamespace:
    """What eval sees of a checkpoint: its identity as stored and read back, and its path."""
    stored = ObjectIdentity.of_asset(asset, "builtin").to_checkpoint()
    return SimpleNamespace(identity=ObjectIdentity(**stored), path="runs/x/best.pt")


def test_checkpoint_accepted_on_its_own_export(drill, tmp_path):
    write_models(tmp_path, [drill])
    exported = load_ycbv_model(tmp_path / drill.name, drill.class_id)
    test = SimpleNamespace(identity=ObjectIdentity.of_asset(exported, str(tmp_path)))
    check_compatible(trained_on(drill), test)


def test_text_rounding_is_the_same_frame_but_a_shift_is_not(drill):
    """Points written with %.6f (what the export did) hash differently yet are the same
    geometry; a 0.1 mm shift or a reordering within 1e-5 m are decided by geometry too."""
    mine = trained_on(drill)
    rounded = SimpleNamespace(model_points=np.round(drill.model_points, 6), name=drill.name,
                              class_id=drill.class_id, symmetry=drill.symmetry,
                              points_hash=lambda: "rounded")
    test = SimpleNamespace(identity=ObjectIdentity.of_asset(rounded, "rounded"))
    assert test.identity.points_hash != mine.identity.points_hash
    check_compatible(mine, test)
    shuffled = drill.model_points[np.random.default_rng(0).permutation(len(drill.model_points))]
    assert ObjectIdentity(**{**mine.identity.to_checkpoint(), "points": shuffled}
                          ).same_frame(mine.identity)
    shifted = ObjectIdentity(**{**mine.identity.to_checkpoint(),
                                "points": drill.model_points + [1e-4, 0, 0]})
    with pytest.raises(CheckpointError, match="differ by more than 0.01 mm"):
        check_compatible(mine, SimpleNamespace(identity=shifted))


def test_old_checkpoints_without_points_fall_back_to_the_hash(drill):
    old = {k: v for k, v in ObjectIdentity.of_asset(drill, "builtin").to_checkpoint().items()
           if k != "points"}
    assert ObjectIdentity(**old).same_frame(ObjectIdentity.of_asset(drill, "builtin"))
    assert not ObjectIdentity(**{**old, "points_hash": "other"}).same_frame(
        ObjectIdentity.of_asset(drill, "builtin"))
