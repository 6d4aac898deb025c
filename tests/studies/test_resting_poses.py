"""studies/13_resting_poses/resting_poses.py: instances classified by their nearest stable
pose, grouped as base, top and side."""

import json
import subprocess

import numpy as np
from scipy.spatial.transform import Rotation

from tests.helpers import ROOT, box_asset, study_command, study_module


def test_a_box_is_classified_by_its_nearest_stable_pose():
    pose_table = study_module("resting_poses").pose_table
    table = pose_table(box_asset((0.05, 0.08, 0.2), name="study_box"))
    assert sorted(table.groups) == ["base", "side", "side", "side", "side", "top"]
    tilt = Rotation.from_euler("x", 10, degrees=True).as_matrix()
    k, angle = table.classify(tilt)  # standing, tipped 10 degrees
    assert table.groups[k] == "base" and np.isclose(angle, 10.0)
    k, _ = table.classify(Rotation.from_euler("x", 180, degrees=True).as_matrix())
    assert table.groups[k] == "top"
    k, angle = table.classify(Rotation.from_euler("y", 90, degrees=True).as_matrix())
    assert table.groups[k] == "side" and np.isclose(angle, 0.0, atol=1e-6)
    assert np.isclose(sum(table.group_probs().values()), 1.0)


def test_the_command_counts_every_instance(tmp_path):
    out = tmp_path / "poses.json"
    run = subprocess.run([*study_command("resting_poses"), "--scenes", "3", "--placement",
                          "upright", "--json", str(out)], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "| 006_mustard_bottle |" in run.stdout
    result = json.loads(out.read_text())
    assert result["placement"] == "upright" and result["scenes"] == 3
    for o in result["objects"].values():
        assert sum(o["poses"]) == o["instances"]
        assert o["instances"] == 0 or np.isclose(sum(o["shares"].values()), 1.0)
