"""studies/10_error_tails/axis_twist.py: the error split into the twist about an axis and its
swing."""

import json
import subprocess

import numpy as np
import pytest

from tests.helpers import ROOT, study_command, study_module


def test_axis_twist_tells_turns_about_the_axis_from_tilts():
    AXES = study_module("axis_twist").AXES
    twist_bins = study_module("axis_twist").twist_bins
    Predictions = study_module("predictions").Predictions
    from scipy.spatial.transform import Rotation

    R_true = Rotation.random(7, random_state=4).as_matrix()
    # low O: a 2-degree tilt about x; moderate: 60 degrees about z (two: the axis kept), 160
    # about x (turned over), 40 about z then 50 about x (neither)
    errors = [("x", [2]), ("x", [2]), ("x", [2]), ("z", [60]), ("z", [60]), ("x", [160]),
              ("xz", [50, 40])]
    E = np.stack([Rotation.from_euler(a, d, degrees=True).as_matrix() for a, d in errors])
    made = Predictions(R_true @ E, R_true, np.array([0.1] * 3 + [0.6] * 4), np.array([0.9]))
    low, moderate = twist_bins("m", made, AXES["z"], tail=30.0)
    assert (low.n, low.misses, moderate.n, moderate.misses) == (3, 0, 4, 1)
    assert low.over_tail == 0.0 and np.isnan(low.tail_axis_kept)  # no tail case: no share
    assert low.mean_swing == pytest.approx(2.0) and low.mean_twist == pytest.approx(0.0, abs=1e-6)
    assert moderate.over_tail == 1.0 and moderate.tail_axis_kept == pytest.approx(2 / 4)
    assert moderate.tail_turned_over == pytest.approx(1 / 4)
    # the three not turned over: twists 60, 60, 40; swings 0, 0, 50
    assert moderate.tail_mean_twist == pytest.approx(160 / 3)
    assert moderate.tail_mean_swing == pytest.approx(50 / 3)


def test_axis_twist_runs_on_models_and_a_test_set(tiny_runs, drill80, tmp_path):
    args = [*study_command("axis_twist"), "--data", str(drill80),
            "--object", "drill", "--checkpoint", str(tiny_runs["pn"]), "--checkpoint",
            str(tiny_runs["dg"])]
    out = subprocess.run([*args, "--json", str(tmp_path / "t.json"), "--plot",
                          str(tmp_path / "t.png")], capture_output=True, text=True, check=True,
                         cwd=ROOT)
    rows = json.loads((tmp_path / "t.json").read_text())["bins"]
    assert [(r["model"], r["label"]) for r in rows] == [
        (m, b) for m in ("pn", "dg") for b in ("low", "moderate")]  # eval-run's method names
    assert (tmp_path / "t.png").stat().st_size > 10_000 and out.stdout.count("| pn |") == 2
    from eval.cli import main as eval_main

    assert eval_main(["--checkpoint", str(tiny_runs["pn"]), "--data", str(drill80), "--object",
                      "drill", "--out", str(tmp_path / "r")]) == 0
    (method,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["methods"].values()
    bins = {b["label"]: b for b in method["rot_err_deg"]["paper_bins"]}
    for r in rows[:2]:  # PN's rows: eval-run's n and mean
        assert r["n"] + r["misses"] == bins[r["label"]]["n"]
        assert r["mean_error"] == pytest.approx(bins[r["label"]]["mean"], abs=1e-6)
        assert max(r["mean_twist"], r["mean_swing"]) <= r["mean_error"] + 1e-9
        assert r["misses"] == bins[r["label"]]["no_output"]
    for flags, message in ((["--tail", "200"], "axis_twist: --tail 200"),
                           (["--plot", str(tmp_path / "t.pdf")], "axis_twist: --plot"),
                           (["--json", str(tmp_path)], "axis_twist: --json")):
        bad = subprocess.run([*args, *flags], capture_output=True, text=True, cwd=ROOT)
        assert bad.returncode == 2 and bad.stderr.startswith(message), flags
        assert "Traceback" not in bad.stderr
