"""eval: metrics against independent computations, occlusion binning, eval-run on the
YCB-Video fixture (gt and PoseCNN inputs) and on a generated dataset."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from eval.binning import FINE_BINS, PAPER_BINS, bin_errors
from eval.cli import main as eval_main
from eval.metrics import accuracy_curve, add, adds, area_under_accuracy, rotation_error_deg
from learn.cli import main as train_main
from sim.assets import builtin_asset

TINY_NET = ["--batch-size", "2", "--points", "32", "--width", "0.25", "--val-fraction", "0",
            "--epochs", "1", "--workers", "0"]


def test_area_under_accuracy_matches_numerical_integration():
    errors = np.random.default_rng(0).exponential(0.03, 500)
    t = np.linspace(0, 0.1, 200_001)
    numeric = np.trapezoid(accuracy_curve(errors, t), t) / 0.1
    assert area_under_accuracy(errors, 0.1) == pytest.approx(numeric, abs=1e-4)
    assert np.isnan(area_under_accuracy([], 0.1))


def test_add_adds_and_symmetric_rotation_error():
    pts = builtin_asset("035_power_drill").model_points
    T = np.eye(4)
    T[:3, 3] = (0.1, 0.0, 0.7)
    moved = T.copy()
    moved[:3, 3] += (0.0, 0.03, 0.04)
    assert add(pts, moved, T) == pytest.approx(0.05)
    turned = T.copy()
    turned[:3, :3] = Rotation.from_rotvec([0, 0, 0.3]).as_matrix()
    assert 0 < adds(pts, turned, T) < add(pts, turned, T)
    clamp = builtin_asset("052_extra_large_clamp")
    R = Rotation.random(5, random_state=1).as_matrix()
    flipped = R @ clamp.symmetry.discrete[-1]
    assert rotation_error_deg(flipped, R).min() > 179.0
    np.testing.assert_allclose(rotation_error_deg(flipped, R, clamp.symmetry.to_json()), 0,
                               atol=1e-5)


def test_bins_report_t_intervals_and_empty_bins():
    rng = np.random.default_rng(2)
    occ = np.concatenate([rng.uniform(0, 0.2, 30), [1.0]])
    err = rng.normal(10, 3, 31)
    low, moderate = bin_errors(err, occ, PAPER_BINS)
    lo, hi = stats.t.interval(0.95, 29, loc=err[:30].mean(), scale=stats.sem(err[:30]))
    assert low.n == 30 and low.ci95 == pytest.approx((hi - lo) / 2)
    assert moderate.n == 1 and np.isnan(moderate.ci95)  # O = 1 lands in the last bin
    fine = bin_errors(err, occ, FINE_BINS)
    assert [b.n for b in fine][2:9] == [0] * 7 and np.isnan(fine[5].mean)
    assert sum(b.n for b in fine) == 31


@pytest.fixture(scope="module")
def ycbv_runs(ycbv_fixture, tmp_path_factory):
    """Tiny drill and banana checkpoints trained on the fixture's own frames."""
    root, _ = ycbv_fixture
    runs = tmp_path_factory.mktemp("runs")
    assert train_main(["--ycbv", str(root), "--split", "keyframe", "--object", "drill",
                       *TINY_NET, "--out", str(runs / "drill")]) == 0
    assert train_main(["--ycbv", str(root), "--split", "train", "--with-syn",
                       "--object", "banana", *TINY_NET, "--out", str(runs / "banana")]) == 0
    return runs


def read_samples(out) -> list[dict]:
    with open(out / "samples.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("inputs", [["--segmentation", "gt", "--translation", "gt"],
                                    ["--segmentation", "posecnn", "--translation", "posecnn"]])
def test_eval_run_on_the_ycbv_fixture(ycbv_fixture, ycbv_runs, tmp_path, monkeypatch, inputs):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root, truth = ycbv_fixture
    out = tmp_path / "report"
    assert eval_main(["--checkpoint", str(ycbv_runs / "drill" / "best.pt"), "--ycbv", str(root),
                      "--posecnn-results", str(root / "results_PoseCNN_RSS2018"), *inputs,
                      "--object", "drill", "--out", str(out)]) == 0
    rows = read_samples(out)
    assert {r["method"] for r in rows} == {"drill", "PoseCNN", "PoseCNN+ICP"}
    by = {(r["method"], r["frame_id"]): r for r in rows}
    assert float(by["drill", "0048/000001"]["occlusion"]) == pytest.approx(
        truth["drill_occlusion"], abs=0.02)
    assert float(by["drill", "0048/000002"]["occlusion"]) < 0.02
    for fid in ("0048/000001", "0048/000002"):  # PoseCNN+ICP is the truth in the fixture
        assert float(by["PoseCNN+ICP", fid]["rot_err_deg"]) < 1e-3
        assert 0.5 < float(by["PoseCNN", fid]["rot_err_deg"]) < 20
        t_err = float(by["drill", fid]["t_err_m"])
        assert (t_err < 1e-9) if "gt" in inputs else (0 < t_err < 0.03)
    report = (out / "report.md").read_text()
    assert "1 target absent" in report and "| PoseCNN+ICP |" in report
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["skipped"]["target absent"] == 1
    for name in ("accuracy_curve.png", "error_vs_occlusion.png", "overlays_0.png"):
        assert (out / name).stat().st_size > 5000


def test_eval_run_refuses_a_checkpoint_of_another_object_or_frame(ycbv_fixture, ycbv_runs,
                                                                   drill80, tmp_path, capsys):
    root, _ = ycbv_fixture
    args = ["--ycbv", str(root), "--object", "drill", "--out", str(tmp_path / "r")]
    assert eval_main(["--checkpoint", str(ycbv_runs / "banana" / "best.pt"), *args]) == 2
    assert "trained for 011_banana" in capsys.readouterr().err
    # the fixture's models are the built-ins written as text: the same frame, accepted
    assert eval_main(["--checkpoint", str(ycbv_runs / "drill" / "best.pt"),
                      "--data", str(drill80), "--object", "drill",
                      "--out", str(tmp_path / "same")]) == 0
    capsys.readouterr()
    # the same frames with the drill model moved by 1 mm: another object frame
    moved = tmp_path / "moved"
    moved.mkdir()
    for entry in root.iterdir():
        if entry.name != "models":
            (moved / entry.name).symlink_to(entry)
    shutil.copytree(root / "models", moved / "models")
    xyz = moved / "models" / "035_power_drill" / "points.xyz"
    np.savetxt(xyz, np.loadtxt(xyz) + [0.001, 0, 0], fmt="%.17g")
    assert eval_main(["--checkpoint", str(ycbv_runs / "drill" / "best.pt"), "--ycbv", str(moved),
                      "--object", "drill", "--out", str(tmp_path / "s")]) == 2
    assert "object frame" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_eval_run_on_synthetic_data_compares_checkpoints(drill80, tmp_path):
    runs = []
    for arch in ("pn", "dg"):
        run = tmp_path / arch
        assert train_main(["--data", str(drill80), "--object", "drill", "--arch", arch,
                           "--batch-size", "16", "--points", "64", "--width", "0.25",
                           "--epochs", "1", "--workers", "0", "--out", str(run)]) == 0
        runs += ["--checkpoint", str(run / "best.pt")]
    out = tmp_path / "report"
    assert eval_main([*runs, "--data", str(drill80), "--object", "drill", "--translation",
                      "centroid", "--out", str(out)]) == 0
    rows = read_samples(out)
    metrics = json.loads((out / "metrics.json").read_text())
    cases = metrics["cases"]
    assert len(rows) == 2 * cases and {r["method"] for r in rows} == {"pn", "dg"}
    for m in metrics["methods"].values():
        assert sum(b["n"] for b in m["rot_err_deg"]["fine_bins"]) == cases
    # seeded: a second run gives the same errors
    assert eval_main([*runs, "--data", str(drill80), "--object", "drill", "--translation",
                      "centroid", "--out", str(tmp_path / "again")]) == 0
    assert read_samples(tmp_path / "again") == rows
