"""sweep.json (sim/dataset/sweep_file.py): level folders and bands, the one writer and reader,
and the summary table, worked by hand."""

import json

import pytest

from sim.dataset.sweep_file import (
    SCHEMA,
    level_band,
    level_dir,
    read_sweep,
    sweep_table,
    write_sweep,
)


def test_level_names_and_bands():
    assert level_dir(0.3) == "O_0.30" and level_dir(0.05) == "O_0.05"
    assert level_band(0.3, 0.025) == pytest.approx((0.275, 0.325))
    assert level_band(0.0, 0.025) == (0.0, 0.025)  # clamped to [0, 1]
    assert level_band(1.0, 0.05) == (0.95, 1.0)


def test_written_sweep_reads_back_and_leaves_no_temporary(tmp_path):
    sweep = {"schema": SCHEMA, "tolerance": 0.025, "command": ["sim-sweep"],
             "levels": [{"level": 0.2, "dir": "O_0.20", "occlusion": [0.175, 0.225],
                         "frames": 2, "status": "pending"}]}
    write_sweep(tmp_path / "sw", sweep)
    assert read_sweep(tmp_path / "sw") == sweep
    assert json.loads((tmp_path / "sw" / "sweep.json").read_text())["schema"] == SCHEMA
    assert sorted(p.name for p in (tmp_path / "sw").iterdir()) == ["sweep.json"]


def test_table_rows_by_hand():
    sweep = {"levels": [
        {"level": 0.2, "occluder": "resting",
         "achieved": {"n": 4, "mean": 0.2, "min": 0.18, "max": 0.22, "within_tolerance": 0.75,
                      "below_band": 0.25, "occluders": {"none": 1, "resting": 3, "floating": 0}}},
        {"level": 0.4, "occluder": "auto", "achieved": {"n": 0}}]}
    lines = sweep_table(sweep).splitlines()
    assert lines[2] == ("| 0.20 | 4 | 0.200 | 0.180 | 0.220 | 75.0% | 25.0% | resting | "
                        "1 | 3 | 0 |")
    assert lines[3] == "| 0.40 | 0 | - | - | - | - | - | auto | - | - | - |"
