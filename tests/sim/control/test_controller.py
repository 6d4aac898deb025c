"""Controlled occlusion: bands met and recomputable from the stored images, the scene left
undisturbed, uniform distributions, sim-sweep (resumable) and its evaluation."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from scipy import stats

from sim.cli.generate import main as generate_main
from sim.cli.inspect import main as inspect_main
from sim.cli.sweep import main as sweep_main
from sim.control.controller import SOLVER_STEPS
from sim.control.request import OcclusionRequest
from sim.control.rootfind import regula_falsi
from sim.dataset.instances import target_occlusion

SMALL = ["--objects", "drill", "--views-per-scene", "6", "--workers", "1"]


def instance_rows(path):
    with h5py.File(path, "r") as h5:
        t = {k: h5["instances"][k][:] for k in h5["instances"]}
        return t, h5["instance"][:]


def test_regula_falsi_reaches_the_band_in_few_steps():
    calls = []

    def measure(s):
        calls.append(s)
        return 0.9 * np.exp(-((s / 0.05) ** 2))  # falls smoothly from 0.9 to 0

    request = OcclusionRequest(0.275, 0.325, 0.3)
    s, o = regula_falsi(measure, 0.3, 0.0, request, SOLVER_STEPS)
    assert request.contains(o) and o == pytest.approx(measure(s))
    assert len(calls) <= 8
    assert regula_falsi(lambda s: 0.2, 0.3, 0.0, request, SOLVER_STEPS) is None  # cannot reach


def test_band_is_met_and_stored_occlusion_recomputes(tmp_path):
    out = tmp_path / "o30"
    assert generate_main([*SMALL, "--frames", "12", "--frames-per-shard", "6",
                          "--occlusion", "0.275:0.325", "--out", str(out)]) == 0
    within, total = 0, 0
    for path in sorted(out.glob("shard-*.h5")):
        t, instance = instance_rows(path)
        for r in np.flatnonzero(t["is_target"]):
            f = t["frame"][r]
            visible = np.count_nonzero(instance[f] == t["instance_id"][r])
            assert visible == t["visible_px"][r]
            recomputed = 1 - visible / t["full_px"][r]
            assert recomputed == pytest.approx(t["occlusion"][r], abs=1e-6)
            assert t["occlusion_target"][r] == pytest.approx(0.3)
            within += abs(recomputed - 0.3) <= 0.025 + 1e-6
            total += 1
        placed = t["placed_occluder"]
        assert not np.any(placed & t["is_target"])
        assert np.all(np.isnan(t["occlusion_target"][~t["is_target"]]))
        for f in np.unique(t["frame"]):  # one occluder at most, a class not already there
            rows = t["frame"] == f
            assert placed[rows].sum() <= 1
            assert len(np.unique(t["class_id"][rows])) == rows.sum()
        assert np.all(t["floating_occluder"][placed] == t["floating_occluder"][
            t["is_target"] & np.isin(t["frame"], t["frame"][placed])])
    assert within >= 0.95 * total


def test_occluders_do_not_disturb_the_shared_scene(tmp_path):
    """Across the views of one settled scene, the objects' poses relative to each other are
    the same: occluders are placed per view and never moved the scene."""
    out = tmp_path / "o50"
    assert generate_main([*SMALL, "--frames", "6", "--frames-per-shard", "6", "--occlusion",
                          "0.45:0.55", "--distractors", "3:3", "--out", str(out)]) == 0
    t, _ = instance_rows(out / "shard-00000.h5")
    scene = ~t["placed_occluder"]
    relative = {}
    for f in np.unique(t["frame"]):
        rows = np.flatnonzero((t["frame"] == f) & scene)
        poses = t["pose"][rows].astype(np.float64)
        base = np.linalg.inv(poses[0])
        relative[f] = {int(c): base @ P for c, P in zip(t["class_id"][rows], poses)}
    first = relative[0]
    for rel in relative.values():
        assert rel.keys() == first.keys()
        for c in rel:
            np.testing.assert_allclose(rel[c], first[c], atol=2e-4)
    assert t["placed_occluder"].sum() >= 3  # most views needed an occluder


def test_uniform_distribution_is_flat(tmp_path):
    out = tmp_path / "uniform"
    assert generate_main([*SMALL, "--frames", "120", "--frames-per-shard", "60",
                          "--views-per-scene", "15", "--occlusion-dist", "uniform:0:0.6",
                          "--modalities", "points", "--workers", "2",  # O needs no rgb; two
                          "--out", str(out)]) == 0  # workers: the run's longest test
    o = target_occlusion(out)
    counts, _ = np.histogram(np.clip(o, 0, 0.6), bins=6, range=(0, 0.6))
    assert stats.chisquare(counts).pvalue > 0.01
    assert np.all(o <= 0.6 + 0.025 + 1e-6)


@pytest.mark.slow
@pytest.mark.timeout(1200)  # minutes of controlled occlusion; beside other slow tests, more
def test_uniform_distribution_is_flat_2000_frames(tmp_path):
    out = tmp_path / "uniform"
    assert generate_main(["--objects", "drill", "--frames", "2000", "--occlusion-dist",
                          "uniform:0:0.6", "--modalities", "points", "--out", str(out)]) == 0
    counts, _ = np.histogram(np.clip(target_occlusion(out), 0, 0.6), bins=6, range=(0, 0.6))
    assert stats.chisquare(counts).pvalue > 0.01


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sw"
    args = [*SMALL, "--levels", "0.1,0.4", "--frames-per-level", "8", "--frames-per-shard",
            "4", "--tolerance", "0.025", "--out", str(out)]
    assert sweep_main(args) == 0
    return out, args


def test_sweep_meets_every_level_and_resumes(sweep, capsys):
    out, args = sweep
    info = json.loads((out / "sweep.json").read_text())
    assert [e["dir"] for e in info["levels"]] == ["O_0.10", "O_0.40"]
    for e in info["levels"]:
        assert e["status"] == "complete" and e["achieved"]["n"] == 8
        o = target_occlusion(out / e["dir"])
        assert np.mean(np.abs(o - e["level"]) <= 0.025 + 1e-6) >= 0.95
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("O_*/shard-*.h5")}
    assert sweep_main(args) == 0  # complete: nothing regenerated
    assert {p: p.stat().st_mtime_ns for p in out.glob("O_*/shard-*.h5")} == stamps
    assert inspect_main([str(out)]) == 0
    assert (out / "inspect" / "sweep.png").stat().st_size > 5000
    assert "| 0.40 | 8 |" in (out / "inspect" / "sweep.md").read_text()


def test_eval_reports_a_sweep_by_level(sweep, tmp_path):
    from eval.cli import main as eval_main
    from learn.cli import main as train_main

    out, _ = sweep
    run = tmp_path / "pn"
    assert train_main(["--data", str(out / "O_0.10"), "--object", "drill", "--batch-size", "4",
                       "--points", "32", "--width", "0.25", "--epochs", "1", "--workers", "0",
                       "--val-fraction", "0", "--out", str(run)]) == 0
    report = tmp_path / "report"
    assert eval_main(["--checkpoint", str(run / "best.pt"), "--data", str(out), "--object",
                      "drill", "--out", str(report)]) == 0
    text = (report / "report.md").read_text()
    assert "By sweep level" in text and "| O=0.10 | O=0.40 |" in text
    groups = json.loads((report / "metrics.json").read_text())["methods"]["pn"][
        "rot_err_deg"]["groups"]
    assert groups["O=0.10"]["n"] == 8 and groups["O=0.40"]["n"] == 8


@pytest.mark.parametrize("args, message", [
    (["--occlusion", "0.5:0.2"], "--occlusion: expected 0 <= LO <= HI <= 1"),
    (["--occlusion-dist", "gauss:0:1"], "--occlusion-dist: expected uniform:LO:HI"),
    (["--occlusion", "0:0.2", "--occlusion-dist", "uniform:0:1"], "give one of them"),
])
def test_bad_occlusion_flags(tmp_path, capsys, args, message):
    assert generate_main(["--objects", "drill", "--frames", "2", "--out", str(tmp_path / "x"),
                          *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_bad_sweep_flags(tmp_path, capsys):
    base = ["--objects", "drill", "--frames-per-level", "2", "--out", str(tmp_path / "s")]
    assert sweep_main([*base, "--levels", "0.2,1.5"]) == 2
    assert "--levels 0.2,1.5" in capsys.readouterr().err
    assert sweep_main([*base, "--levels", "0.2", "--occlusion", "0:1"]) == 2
    assert "sim-sweep sets them per level" in capsys.readouterr().err
