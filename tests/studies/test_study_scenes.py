"""studies/02_scenes_or_views/study_scenes.py: one run per training set, its section written
into the write-up."""

import subprocess

from tests.helpers import ROOT, study_command


def test_study_scenes_trains_one_run_per_set_and_writes_its_section(tmp_path, drill80):
    """Two sets of 80 frames (4 scenes x 20 views, 2 x 40): one run each, the table in the
    doc's scenes section (rows by scenes), both plots; a rerun trains nothing again."""
    from sim.cli.generate import main

    other = tmp_path / "v40"
    assert main(["--objects", "drill", "--frames", "80", "--frames-per-shard", "40",
                 "--views-per-scene", "40", "--distractors", "2:3", "--workers", "2",
                 "--modalities", "points", "--out", str(other)]) == 0
    doc = tmp_path / "learning.md"
    doc.write_text("# Learning\n\nbefore\n\n<!-- scenes:begin -->\nold\n<!-- scenes:end -->\n"
                   "\nafter\n")
    command = [*study_command("study_scenes"), "--train", str(other),
               str(drill80), "--test", str(drill80), "--runs", str(tmp_path / "runs"),
               "--epochs", "1", "--batch-size", "16", "--doc", str(doc), "--plots",
               str(tmp_path / "img")]
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    text = doc.read_text()
    assert "old" not in text and text.startswith("# Learning\n\nbefore") and "after" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and " x " in line
            and "frames" not in line]
    assert [row.split(" | ")[0] for row in rows] == ["| 2 x 40", "| 4 x 20"]
    assert all(row.split(" | ")[1] == "80" for row in rows)
    assert (tmp_path / "img" / "learning_scenes_pn.png").stat().st_size > 0
    assert (tmp_path / "img" / "learning_scenes_pn_curves.png").stat().st_size > 0
    again = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    assert again.returncode == 0 and "==" not in again.stdout  # nothing trained again


def test_study_scenes_refuses_sets_of_different_sizes(tmp_path, drill80, reference):
    done = subprocess.run([*study_command("study_scenes"), "--train",
                           str(drill80), str(reference), "--test", str(drill80), "--runs",
                           str(tmp_path / "runs")], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert "--train: the sets must have one frame count, got [6, 80]" in done.stderr
    assert "Traceback" not in done.stderr
