"""scripts/run_steps.sh: steps skipped when done, resumed when begun, and a failure lets the
next run."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import ROOT


def run_steps(work: Path, steps: str) -> subprocess.CompletedProcess:
    """``steps`` run by bash in ``work`` with scripts/run_steps.sh sourced, BIN = this venv."""
    script = (f"set -uo pipefail; BIN={Path(sys.executable).parent}; "
              f"source {ROOT / 'scripts/run_steps.sh'}; {steps}")
    return subprocess.run(["bash", "-c", script], cwd=work, capture_output=True, text=True)


def test_a_done_step_is_skipped_and_a_failed_one_lets_the_next_run(tmp_path):
    """The reduced twin of the test below (which trains, resumes and reports): a second pass
    rewrites nothing, and a failed data or train step prints FAILED, leaves no DONE or
    manifest and the next step still runs."""
    data = "data ds --objects drill --frames 6 --frames-per-shard 3 --views-per-scene 3 " \
           "--distractors 2:3 --seed 0"
    first = run_steps(tmp_path, f"{data}; data bad --objects nosuch --frames 2; "
                                f"train pn drill {tmp_path / 'none'} badrun 1; echo next")
    assert "FAILED bad" in first.stdout and "FAILED badrun" in first.stdout
    assert first.stdout.rstrip().endswith("next") and not (tmp_path / "badrun/DONE").exists()
    assert "Traceback" not in first.stderr and not (tmp_path / "bad/manifest.json").exists()
    manifest = tmp_path / "ds/manifest.json"
    assert json.loads(manifest.read_text())["status"] == "complete"
    stamp = manifest.stat().st_mtime_ns
    again = run_steps(tmp_path, data)
    assert again.returncode == 0 and again.stdout == "", again.stdout + again.stderr
    assert manifest.stat().st_mtime_ns == stamp


@pytest.mark.slow
def test_run_steps_skip_what_is_done_resume_what_is_begun_and_go_on_after_a_failure(
        tmp_path, drill80):
    """The steps of scripts/table1.sh and table1_studies.sh on real tools: a second pass
    rewrites nothing, a run without DONE resumes from its last.pt (its first epoch kept as it
    was), and a failed step prints FAILED and the next one still runs."""
    tiny = "--batch-size 16 --points 64 --width 0.25 --workers 0"
    steps = (f"data ds --objects drill --frames 6 --frames-per-shard 3 --views-per-scene 3 "
             f"--distractors 2:3 --seed 0; train pn drill {drill80} run 1 {tiny}; "
             f"report run/last.pt {drill80} drill rep")
    first = run_steps(tmp_path, steps)
    assert first.returncode == 0, first.stderr
    assert "FAILED" not in first.stdout and first.stdout.count("=== ") == 1
    made = [tmp_path / p for p in ("ds/manifest.json", "run/DONE", "run/last.pt",
                                   "rep/metrics.json")]
    assert json.loads(made[0].read_text())["status"] == "complete"
    stamps = [p.stat().st_mtime_ns for p in made]

    again = run_steps(tmp_path, steps)
    assert again.returncode == 0 and again.stdout == "", again.stdout + again.stderr
    assert [p.stat().st_mtime_ns for p in made] == stamps

    epoch1 = (tmp_path / "run/metrics.csv").read_text().splitlines()[1]
    (tmp_path / "run/DONE").unlink()
    resumed = run_steps(tmp_path, f"train pn drill {drill80} run 2 {tiny}")
    assert resumed.returncode == 0 and "FAILED" not in resumed.stdout, resumed.stderr
    rows = (tmp_path / "run/metrics.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[1] == epoch1 and (tmp_path / "run/DONE").exists()

    failed = run_steps(tmp_path, f"train pn drill {tmp_path / 'none'} bad 1 {tiny}; "
                                 f"report bad/last.pt {drill80} drill badrep; echo next")
    assert "FAILED bad" in failed.stdout and "FAILED report badrep" in failed.stdout
    assert failed.stdout.rstrip().endswith("next") and not (tmp_path / "bad/DONE").exists()
    assert "Traceback" not in failed.stderr
