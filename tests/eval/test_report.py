"""eval: metrics against independent computations and values worked out by hand (VOCap),
occlusion binning, eval-run on the YCB-Video fixture (gt and PoseCNN inputs, a missed
detection, O below 0, a tiny segment, a symmetric object) and on generated data and sweeps."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import shutil

import h5py
import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from eval.binning import FINE_BINS, PAPER_BINS, bin_errors, describe
from eval.cli import main as eval_main
from eval.evaluate import evaluate
from eval.metrics import accuracy_curve, add, adds, rotation_error_deg, vocap_auc
from eval.report import write_report
from eval.testsets import ycbv_test_set
from learn.cli import main as train_main
from sim.assets import Symmetry, builtin_asset
from tests.ycbv_fixture import MISSED

TINY_NET = ["--batch-size", "2", "--points", "32", "--width", "0.25", "--val-fraction", "0",
            "--epochs", "1", "--workers", "0"]


def test_vocap_auc_matches_the_toolbox_by_hand():
    """VOCap (YCB_Video_toolbox plot_accuracy_keyframe.m), worked out by hand: each step
    (d_{k-1}, d_k] counts the accuracy k / n reached at its right end, the last one runs to the
    cap; the sum is divided by the cap."""
    d = [0.01, 0.02, 0.02, 0.03, 0.03, 0.03, 0.04, 0.04, 0.04, 0.084]
    # 0.01*.1 + 0.01*.2 + 0.01*.4 + 0.01*.7 + 0.044*1 + (0.1 - 0.084)*1 = 0.074, / 0.1
    assert vocap_auc(d, 0.1) == pytest.approx(0.740, abs=1e-12)
    # the exact integral of the accuracy curve would be mean(0.1 - d) / 0.1 = 0.656
    assert np.mean(0.1 - np.array(d)) / 0.1 == pytest.approx(0.656)
    # misses (inf) and errors above the cap fail every threshold but count in n = 4:
    # 0.02*.25 + 0.03*.5 + (0.1 - 0.05)*.5 = 0.045, / 0.1
    assert vocap_auc([0.02, np.inf, 0.05, 0.2], 0.1) == pytest.approx(0.45, abs=1e-12)
    assert vocap_auc([0.0], 0.1) == 1.0  # a zero error: full credit from t = 0
    assert vocap_auc([90.0], 180.0) == 1.0  # the exact integral: 0.5
    assert vocap_auc([np.inf, 0.3], 0.1) == 0.0
    assert np.isnan(vocap_auc([], 0.1))


def test_vocap_exceeds_the_integral_by_its_largest_error_over_n():
    errors = np.random.default_rng(0).exponential(0.03, 500)
    t = np.linspace(0, 0.1, 200_001)
    integral = np.trapezoid(accuracy_curve(errors, t), t) / 0.1
    largest = errors[errors <= 0.1].max()
    assert vocap_auc(errors, 0.1) == pytest.approx(integral + largest / (500 * 0.1), abs=1e-4)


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


def test_every_case_lands_in_exactly_one_bin():
    """O is binned clipped to [0, 1]; bin edges are exact (0.3 in 0.3-0.4 only, a value just
    under 0.8 in 0.7-0.8)."""
    occ = np.array([-0.05, 0.0, 0.3, 0.7999999999999999, 0.8, 1.0, 1.02, 0.19999])
    fine = bin_errors(np.ones(len(occ)), occ, FINE_BINS)
    assert [b.n for b in fine] == [2, 1, 0, 1, 0, 0, 0, 1, 1, 2]
    assert [b.n for b in bin_errors(np.ones(len(occ)), occ, PAPER_BINS)] == [3, 5]


def test_misses_count_in_n_but_not_in_the_mean():
    b = describe(np.array([10.0, np.inf, 20.0, np.inf]))
    assert (b.n, b.no_output, b.mean, b.median) == (4, 2, 15.0, 15.0)
    assert b.ci95 == pytest.approx(stats.t.ppf(0.975, 1) * np.std([10, 20], ddof=1) / np.sqrt(2))
    empty = describe(np.array([np.inf]))
    assert (empty.n, empty.no_output) == (1, 1) and np.isnan(empty.mean)


def table_rows(report: str, header_start: str) -> dict[str, list[str]]:
    """method -> cells of the first Markdown table after the line starting with
    ``header_start``."""
    lines = report.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    rows, started = {}, False
    for line in lines[at + 1:]:
        if line.startswith("|"):
            started = True
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not cells[0].startswith(("method", "---")):
                rows[cells[0]] = cells[1:]
        elif started:
            break
    return rows


def cell_n(cell: str) -> tuple[int, int]:
    """(n, misses) of a report cell like ``12.3 ± 4.5 (7; 2 no output)`` or ``- (0)``."""
    m = re.search(r"\((\d+)(?:; (\d+) no output)?\)$", cell)
    return int(m.group(1)), int(m.group(2) or 0)


def assert_every_case_once_per_table(report: str, cases: int, methods: set[str]) -> None:
    """Each table of report.md that bins cases (paper bins, 0.1 bins, sweep levels) holds
    every case of every method exactly once."""
    for header in ("### ", "By occlusion factor", "By sweep level or benchmark part"):
        for start in [i for i, line in enumerate(report.splitlines()) if line.startswith(header)]:
            rows = table_rows("\n".join(report.splitlines()[start:]), header)
            assert set(rows) == methods
            for cells in rows.values():
                binned = cells[:2] if header == "### " else cells
                assert sum(cell_n(c)[0] for c in binned) == cases, (header, cells)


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


def samples_rows(out) -> list[dict]:
    with open(out / "samples.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("inputs", [["--segmentation", "gt", "--translation", "gt"],
                                    ["--segmentation", "posecnn", "--translation", "posecnn"]])
def test_eval_run_on_the_ycbv_fixture(ycbv_fixture, ycbv_runs, tmp_path, monkeypatch, inputs):
    """Both cameras in one list; PoseCNN's missed detection is a miss for PoseCNN (and, with
    its segmentation, for every method) and stays a case; the 20-point segment is scored."""
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root, truth = ycbv_fixture
    out = tmp_path / "report"
    assert eval_main(["--checkpoint", str(ycbv_runs / "drill" / "best.pt"), "--ycbv", str(root),
                      "--posecnn-results", str(root / "results_PoseCNN_RSS2018"), *inputs,
                      "--object", "drill", "--out", str(out)]) == 0
    rows = samples_rows(out)
    assert {r["method"] for r in rows} == {"drill", "PoseCNN", "PoseCNN+ICP"}
    assert len(rows) == 3 * 3  # every method on every case
    by = {(r["method"], r["frame_id"]): r for r in rows}
    assert float(by["drill", "0048/000001"]["occlusion"]) == pytest.approx(
        truth["drill_occlusion"], abs=0.02)
    assert float(by["drill", "0048/000002"]["occlusion"]) < 0.02
    assert float(by["drill", MISSED[0]]["occlusion"]) == pytest.approx(
        truth["tiny_occlusion"], abs=1e-3)
    for fid in ("0048/000001", "0048/000002"):  # PoseCNN+ICP is the truth in the fixture
        assert float(by["PoseCNN+ICP", fid]["rot_err_deg"]) < 1e-3
        assert 0.5 < float(by["PoseCNN", fid]["rot_err_deg"]) < 20
        t_err = float(by["drill", fid]["t_err_m"])
        assert (t_err < 1e-9) if "gt" in inputs else (0 < t_err < 0.03)
    for method in ("PoseCNN", "PoseCNN+ICP"):
        miss = by[method, MISSED[0]]
        assert miss["output"] == "False" and float(miss["add_m"]) == np.inf
    tiny = by["drill", MISSED[0]]  # 20 label points: scored with gt segmentation
    assert tiny["output"] == ("True" if "gt" in inputs else "False")
    report = (out / "report.md").read_text()
    assert "2 target absent" in report
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["cases"] == 3 and metrics["skipped"] == {"target absent": 2}
    missed = {"drill": 0 if "gt" in inputs else 1, "PoseCNN": 1, "PoseCNN+ICP": 1}
    main = table_rows(report, "### rotation error")
    for method, m in metrics["methods"].items():
        assert m["rot_err_deg"]["all"]["n"] == 3
        assert m["rot_err_deg"]["all"]["no_output"] == missed[method]
        assert main[method][4] == str(missed[method])  # the no-output column
    # ICP poses are exact: ADD 0 on the two detected cases, a miss on the third. VOCap: the
    # step from 0 to 0.1 m at accuracy 2/3 (dropping the miss would give 1.0)
    icp = metrics["methods"]["PoseCNN+ICP"]["rot_err_deg"]
    assert icp["vocap_auc_add"] == pytest.approx(2 / 3) and main["PoseCNN+ICP"][7] == "0.667"
    assert icp["vocap_auc_rotation_180"] == pytest.approx(2 / 3, abs=1e-5)
    # PoseCNN's VOCap is the integral plus its largest error / (n cap), over all 3 cases
    add_m = np.array([float(by["PoseCNN", f]["add_m"]) for f in ("0048/000001", "0048/000002")])
    expected = (np.sum(0.1 - add_m) + add_m.max()) / (3 * 0.1)
    assert metrics["methods"]["PoseCNN"]["rot_err_deg"]["vocap_auc_add"] == pytest.approx(
        expected)
    assert_every_case_once_per_table(report, 3, set(missed))
    for name in ("accuracy_curve.png", "error_vs_occlusion.png", "overlays_0.png"):
        assert (out / name).stat().st_size > 5000


def test_symmetric_object_below_zero_occlusion(ycbv_fixture, tmp_path, monkeypatch):
    """The clamp of 0050/000001: O below 0 (clipped into the first bins, counted); PoseCNN's
    pose is the truth turned by the clamp's 2-fold symmetry: 180 degrees off without the
    symmetry, 0 with it."""
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root, truth = ycbv_fixture
    assert truth["clamp_occlusion"] < -0.05
    test = ycbv_test_set(root, "clamp", "keyframe", "gt", "gt",
                         root / "results_PoseCNN_RSS2018", progress=False)
    assert [c.frame_id for c in test.cases] == ["0050/000001"]
    assert test.cases[0].occlusion == pytest.approx(truth["clamp_occlusion"], abs=0.01)
    clamp = builtin_asset("052_extra_large_clamp").symmetry
    reports = {}
    for kind, symmetry in (("none", Symmetry()), ("discrete", clamp)):
        test.identity = dataclasses.replace(test.identity, symmetry=symmetry.to_json())
        out = tmp_path / kind
        metrics = write_report(out, test, evaluate([], test))
        reports[kind] = (out / "report.md").read_text(), metrics
        assert "1 cases clipped (1 below 0, 0 above 1)" in reports[kind][0]
        assert_every_case_once_per_table(reports[kind][0], 1, {"PoseCNN", "PoseCNN+ICP"})
        plain = metrics["PoseCNN"]["rot_err_deg"]
        assert plain["all"]["mean"] == pytest.approx(180.0, abs=1e-3)
        assert plain["paper_bins"][0]["n"] == 1 and plain["fine_bins"][0]["n"] == 1
    assert "symmetry-aware" not in reports["none"][0]
    sym = reports["discrete"][1]["PoseCNN"]["rot_err_sym_deg"]
    assert sym["all"]["mean"] == pytest.approx(0.0, abs=1e-3)
    assert sym["vocap_auc_rotation_180"] == pytest.approx(1.0)
    sym_rows = table_rows(reports["discrete"][0], "### symmetry-aware rotation error")
    assert sym_rows["PoseCNN"][2] == "0.0 (1)"


def test_eval_run_on_posecnn_results_alone_bins_o_below_zero(ycbv_fixture, tmp_path,
                                                             monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root, _ = ycbv_fixture
    out = tmp_path / "clamp"
    assert eval_main(["--ycbv", str(root), "--posecnn-results",
                      str(root / "results_PoseCNN_RSS2018"), "--object", "clamp",
                      "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "(symmetry: discrete)" in report  # from the fixture's models_info.json
    assert_every_case_once_per_table(report, 1, {"PoseCNN", "PoseCNN+ICP"})
    fine = table_rows(report, "By occlusion factor")  # the first: plain rotation error
    assert fine["PoseCNN"][0] == "180.0 (1)"  # the 0.0-0.1 bin
    assert table_rows(report, "### symmetry-aware")["PoseCNN"][2] == "0.0 (1)"


def test_posecnn_results_need_keyframes(ycbv_fixture, tmp_path, capsys):
    root, _ = ycbv_fixture
    assert eval_main(["--ycbv", str(root), "--list", "data_syn", "--posecnn-results",
                      str(root / "results_PoseCNN_RSS2018"), "--object", "banana",
                      "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "cover keyframe.txt only; 1 frames of --list data_syn are not keyframes" in err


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


@pytest.fixture(scope="module")
def synthetic_runs(tiny_runs) -> list[str]:
    """--checkpoint flags of the tiny PN and DG drill checkpoints."""
    return [flag for arch in ("pn", "dg") for flag in ("--checkpoint", str(tiny_runs[arch]))]


def test_eval_run_on_synthetic_data_compares_checkpoints(drill80, synthetic_runs, tmp_path):
    out = tmp_path / "report"
    assert eval_main([*synthetic_runs, "--data", str(drill80), "--object", "drill",
                      "--translation", "centroid", "--out", str(out)]) == 0
    rows = samples_rows(out)
    metrics = json.loads((out / "metrics.json").read_text())
    cases = metrics["cases"]
    assert len(rows) == 2 * cases and {r["method"] for r in rows} == {"pn", "dg"}
    for m in metrics["methods"].values():
        assert sum(b["n"] for b in m["rot_err_deg"]["fine_bins"]) == cases
    assert_every_case_once_per_table((out / "report.md").read_text(), cases, {"pn", "dg"})
    # seeded: a second run gives the same errors
    assert eval_main([*synthetic_runs, "--data", str(drill80), "--object", "drill",
                      "--translation", "centroid", "--out", str(tmp_path / "again")]) == 0
    assert samples_rows(tmp_path / "again") == rows


def shrink_segment(shard, row: int, keep: int) -> None:
    """Keep the first ``keep`` stored points of instance ``row`` (rewrites the points)."""
    with h5py.File(shard, "r+") as h5:
        t = h5["instances"]
        off, pts = t["points_offsets"][:], t["points"][:]
        drop = off[row + 1] - off[row] - keep
        pts = np.concatenate([pts[:off[row] + keep], pts[off[row + 1]:]])
        off[row + 1:] -= drop
        del t["points"], t["points_offsets"]
        t["points"], t["points_offsets"] = pts, off


def test_small_and_empty_segments_are_cases(reference, synthetic_runs, tmp_path):
    """Every target instance is a case: one of 5 points is scored, one of none is a miss of
    every checkpoint; none is skipped."""
    data = tmp_path / "ds"
    shutil.copytree(reference, data)
    shard = data / "shard-00000.h5"
    expected = 0  # target instances (all drills), counted independently of eval
    for path in sorted(data.glob("shard-*.h5")):
        with h5py.File(path) as h5:
            expected += int(np.count_nonzero(h5["instances/is_target"][:]))
    with h5py.File(shard) as h5:
        targets = np.flatnonzero(h5["instances/is_target"][:])
        frames = [f"shard-00000.h5:{h5['instances/frame'][r]}" for r in targets[:2]]
    shrink_segment(shard, int(targets[0]), 5)
    shrink_segment(shard, int(targets[1]), 0)
    out = tmp_path / "report"
    assert eval_main([*synthetic_runs, "--data", str(data), "--object", "drill",
                      "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["cases"] == expected and metrics["skipped"] == {}
    rows = {(r["method"], r["frame_id"]): r for r in samples_rows(out)}
    assert rows["pn", frames[0]]["output"] == "True"  # 5 points: scored
    assert rows["pn", frames[1]]["output"] == "False"  # no points: a miss
    for m in metrics["methods"].values():
        assert m["rot_err_deg"]["all"]["n"] == expected
        assert m["rot_err_deg"]["all"]["no_output"] == 1
    report = (out / "report.md").read_text()
    assert "none skipped" in report
    assert_every_case_once_per_table(report, expected, {"pn", "dg"})


def test_eval_reports_sweeps_by_level_and_occluder(reference, synthetic_runs, tmp_path):
    """A sweep folder of two levels whose frames record no, resting and floating occluders:
    tables by nominal level, by level and occluder, and by achieved O and occluder."""
    sweep = tmp_path / "sweep"
    for name in ("O_0.10", "O_0.40"):
        shutil.copytree(reference, sweep / name)
    for frame, floating in ((0, False), (1, True)):  # frame 0 resting, frame 1 floating
        with h5py.File(sweep / "O_0.40" / "shard-00000.h5", "r+") as h5:
            t = h5["instances"]
            rows = np.flatnonzero(t["frame"][:] == frame)
            placed, flo = t["placed_occluder"][:], t["floating_occluder"][:]
            placed[rows[-1]] = True
            flo[rows[-1]] = flo[rows[t["is_target"][:][rows]]] = floating
            t["placed_occluder"][:], t["floating_occluder"][:] = placed, flo
    (sweep / "sweep.json").write_text(json.dumps({"levels": [
        {"level": 0.1, "dir": "O_0.10"}, {"level": 0.4, "dir": "O_0.40"}]}))
    out = tmp_path / "report"
    assert eval_main([*synthetic_runs, "--data", str(sweep), "--object", "drill",
                      "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    cases = metrics["cases"]
    per_level = cases // 2
    report = (out / "report.md").read_text()
    assert_every_case_once_per_table(report, cases, {"pn", "dg"})
    by_occluder = table_rows(report, "By level or part and occluder")
    assert set(by_occluder) == {f"{m} ({o})" for m in ("pn", "dg")
                                for o in ("none", "resting", "floating")}
    assert [cell_n(c)[0] for c in by_occluder["pn (resting)"]] == [0, 1]
    assert [cell_n(c)[0] for c in by_occluder["pn (floating)"]] == [0, 1]
    assert [cell_n(c)[0] for c in by_occluder["pn (none)"]] == [per_level, per_level - 2]
    achieved = table_rows(report, "By achieved O and occluder")
    assert sum(cell_n(c)[0] for name in ("pn (none)", "pn (resting)", "pn (floating)")
               for c in achieved[name]) == cases
    assert (f"O=0.40: {per_level - 2} none, 1 resting, 1 floating" in report)
    samples = [r for r in samples_rows(out) if r["method"] == "pn" and r["group"] == "O=0.40"]
    assert {r["frame_id"]: r["occluder"] for r in samples}["shard-00000.h5:1"] == "floating"
