"""BOP reading helpers (sim/formats/bop_reader.py): object ids, targets files, JSON errors."""

import json

import pytest

from sim.formats.bop_reader import BOPError, bop_object_id, read_json, read_targets


@pytest.mark.parametrize("name, expected", [("15", 15), ("obj_000015", 15), ("drill", 15),
                                            ("035_power_drill", 15), ("banana", 10)])
def test_object_ids(name, expected):
    assert bop_object_id(name) == expected


def test_unknown_object_is_named():
    with pytest.raises(BOPError, match="--object teapot: expected an object id"):
        bop_object_id("teapot")


def test_targets_and_their_errors(tmp_path):
    good = tmp_path / "test_targets_bop19.json"
    good.write_text(json.dumps([{"scene_id": 48, "im_id": 1, "obj_id": 15, "inst_count": 1},
                                {"scene_id": 48, "im_id": 2, "obj_id": 1, "inst_count": 1}]))
    assert read_targets(good) == {(48, 1, 15), (48, 2, 1)}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([{"scene_id": 48}]))
    with pytest.raises(BOPError, match="expected a list of"):
        read_targets(bad)
    broken = tmp_path / "broken.json"
    broken.write_text("[{")
    with pytest.raises(BOPError, match=r"broken.json: not JSON \(.*line 1\)"):
        read_json(broken)
    with pytest.raises(BOPError, match="missing"):
        read_json(tmp_path / "none.json")
