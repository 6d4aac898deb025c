"""Object identity by geometry: a checkpoint
trained on shards is accepted on their own sim-export, whose points.xyz is text, and on the
same object built by another manifold3d (other sampled points, the same surface); refused on
another object frame, a scaled object or a part of it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from eval.evaluate import check_compatible
from learn.checkpoint import CheckpointError, ObjectIdentity
from sim.assets import load_catalog
from sim.assets.loader import load_ycbv_model
from sim.formats.ycbv_writer import write_models
from tests.helpers import TEST_DATA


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
    geometry; a reordering is the same points; a 1 mm shift is off the surface."""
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
    shifted = ObjectIdentity.of_asset(drill, "builtin")
    shifted = SimpleNamespace(identity=ObjectIdentity(
        **{**shifted.to_checkpoint(), "points": drill.model_points + [1e-3, 0, 0]},
        mesh=drill.mesh.copy().apply_translation([1e-3, 0, 0])))
    with pytest.raises(CheckpointError, match=r"lie up to 1\.\d+ mm off the object's surface"):
        check_compatible(mine, shifted)


def test_old_checkpoints_without_points_fall_back_to_the_hash(drill):
    old = {k: v for k, v in ObjectIdentity.of_asset(drill, "builtin").to_checkpoint().items()
           if k != "points"}
    assert ObjectIdentity(**old).same_frame(ObjectIdentity.of_asset(drill, "builtin"))
    assert not ObjectIdentity(**{**old, "points_hash": "other"}).same_frame(
        ObjectIdentity.of_asset(drill, "builtin"))


RECORDS = sorted((TEST_DATA / "builtin_shapes").glob("manifold3d-*.npz"))


@pytest.mark.parametrize("record", RECORDS, ids=lambda p: p.stem)
def test_checkpoint_of_either_manifold3d_build_is_accepted(drill, record):
    """A checkpoint trained on the drill as manifold3d 3.5.5 or 4.0.0 built it stores that
    build's model points (which differ by millimetres between the builds): eval accepts it on
    the drill of this install."""
    old = np.load(record)["035_power_drill/model_points"]
    stored = {**ObjectIdentity.of_asset(drill, "builtin").to_checkpoint(), "points": old,
              "points_hash": "trained-before"}
    ckpt = SimpleNamespace(identity=ObjectIdentity(**stored), path="runs/old/best.pt")
    check_compatible(ckpt, SimpleNamespace(identity=ObjectIdentity.of_asset(drill, "builtin")))


def _checkpoint_with(points: np.ndarray, drill) -> SimpleNamespace:
    stored = {**ObjectIdentity.of_asset(drill, "builtin").to_checkpoint(), "points": points}
    return SimpleNamespace(identity=ObjectIdentity(**stored), path="runs/x/best.pt")


def test_scaled_other_or_partial_object_is_refused(drill):
    test = SimpleNamespace(identity=ObjectIdentity.of_asset(drill, "builtin"))
    with pytest.raises(CheckpointError, match="off the object's surface"):
        check_compatible(_checkpoint_with(drill.model_points * 1.01, drill), test)
    pitcher = load_catalog(None).get("pitcher").model_points
    with pytest.raises(CheckpointError, match="off the object's surface"):
        check_compatible(_checkpoint_with(pitcher, drill), test)
    # the drill without its front: every point on the surface, but a part is missing
    points = drill.model_points
    front = points[:, 0] > np.quantile(points[:, 0], 0.8)
    with pytest.raises(CheckpointError, match="a part of one is missing on the other"):
        check_compatible(_checkpoint_with(points[~front], drill), test)
