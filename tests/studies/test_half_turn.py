"""studies/10_error_tails/half_turn.py: the cases whose ends are swapped."""

import json
import subprocess

import numpy as np
import pytest

from tests.helpers import ROOT, study_command, study_module


def test_half_turn_finds_the_cases_whose_ends_are_swapped():
    HALF_TURNS = study_module("half_turn").HALF_TURNS
    half_turn_bins = study_module("half_turn").half_turn_bins
    from scipy.spatial.transform import Rotation

    R_true = Rotation.random(8, random_state=1).as_matrix()
    wobble = Rotation.from_rotvec([0.0, 0.0, np.radians(5.0)]).as_matrix()
    # cases 0-2 (low O): right to 5 degrees; 3-4 (low O) and 5-7 (moderate): the half turn
    # about y, then the 5-degree wobble in the object frame
    R_pred = np.stack([R @ wobble if i < 3 else R @ HALF_TURNS["y"] @ wobble
                       for i, R in enumerate(R_true)])
    low, moderate = half_turn_bins(R_pred, R_true, np.array([0.1] * 5 + [0.5] * 3),
                                   HALF_TURNS["y"])
    assert (low.n, moderate.n) == (5, 3)
    assert low.nearer_turn == 0.4 and moderate.nearer_turn == 1.0
    assert low.mean_up_to_turn == pytest.approx(5.0) and moderate.median_up_to_turn == \
        pytest.approx(5.0)
    # a half turn composed with a 5-degree turn about a perpendicular axis is 180 degrees away
    assert moderate.median == pytest.approx(180.0, abs=1e-3)  # acos near -1
    assert low.median == pytest.approx(5.0)


def test_half_turn_runs_on_a_model_and_a_test_set(tiny_runs, drill80, tmp_path):
    out = subprocess.run([*study_command("half_turn"), "--checkpoint",
                          str(tiny_runs["pn"]), "--data", str(drill80), "--object", "drill",
                          "--axis", "z"], capture_output=True, text=True, check=True, cwd=ROOT)
    rows = [line.split("|")[1:-1] for line in out.stdout.splitlines()
            if line.startswith("| low") or line.startswith("| moderate")]
    assert len(rows) == 2
    for _, _, mean, median, mean_turn, median_turn, share in rows:
        assert float(mean_turn) <= float(mean) and float(median_turn) <= float(median)
        assert 0 <= float(share.strip(" %")) <= 100
    # its errors as labelled are eval-run's, bin by bin
    from eval.cli import main as eval_main

    report = tmp_path / "report"
    assert eval_main(["--checkpoint", str(tiny_runs["pn"]), "--data", str(drill80), "--object",
                      "drill", "--out", str(report)]) == 0
    (method,) = json.loads((report / "metrics.json").read_text())["methods"].values()
    bins = {b["label"]: b for b in method["rot_err_deg"]["paper_bins"]}
    for label, n, mean, *_ in rows:
        assert int(n) == bins[label.strip()]["n"]
        assert abs(float(mean) - bins[label.strip()]["mean"]) <= 0.05
    bad = subprocess.run([*study_command("half_turn"), "--checkpoint",
                          str(tiny_runs["pn"]), "--data", str(drill80), "--object", "banana"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.startswith("half_turn: ")
    assert "Traceback" not in bad.stderr
    other = subprocess.run([*study_command("half_turn"), "--checkpoint",
                            str(ROOT / "weights/pn_banana.pt"), "--data", str(drill80),
                            "--object", "drill"], capture_output=True, text=True, cwd=ROOT)
    assert other.returncode == 2 and "trained for 011_banana" in other.stderr


def test_half_turn_scores_a_registered_scan_as_eval_run_does(tiny_runs, scan_scenes, tmp_path):
    reg, data = scan_scenes
    args = [*study_command("half_turn"), "--checkpoint",
            str(tiny_runs["pn"]), "--data", str(data), "--object", "drill"]
    bad = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    # one line of error (the sample scan has no texture image: a warning before it)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines()[-1].startswith("half_turn: ")
    assert "object frame" in bad.stderr
    out = subprocess.run([*args, "--registration", str(reg), "--json", str(tmp_path / "t.json")],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    from eval.cli import main as eval_main

    assert eval_main([*args[3:], "--registration", str(reg), "--out", str(tmp_path / "r")]) == 0
    (method,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["methods"].values()
    bins = {b["label"]: b for b in method["rot_err_deg"]["paper_bins"]}
    turned = {b["label"]: b for b in json.loads((tmp_path / "t.json").read_text())["bins"]}
    assert "| low |" in out.stdout and set(turned) == {"low", "moderate"}
    assert all(b["n"] > 0 for b in turned.values())  # both bins compared
    for label, b in turned.items():
        assert b["n"] == bins[label]["n"]
        assert b["mean"] == pytest.approx(bins[label]["mean"], abs=1e-6)
