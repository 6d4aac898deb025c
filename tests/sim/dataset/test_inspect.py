"""sim-inspect: report, plots, integrity check."""

from __future__ import annotations

import re
import shutil

import cv2
import h5py
import numpy as np

from sim.cli.inspect import main


def test_report_counts_and_pictures(reference, tmp_path, capsys):
    out = tmp_path / "inspect"
    assert main([str(reference), "--out", str(out), "--frames", "2"]) == 0
    text = (out / "report.md").read_text()
    assert "**6 frames" in text and "all shards whole" in text
    with h5py.File(reference / "shard-00000.h5") as a, h5py.File(reference / "shard-00001.h5") as b:
        n = len(a["instances/class_id"]) + len(b["instances/class_id"])
    assert f"{n} instances in 2 shards" in text
    sheet = cv2.imread(str(out / "contact_sheet.png"))
    assert sheet.shape == (480, 1280, 3)  # 2 frames x 4 panels, at half size
    # the overlay panel shows the target: green (visible) pixels exist in every row
    overlay = sheet[:, 960:]
    green = (overlay[..., 1] > 180) & (overlay[..., 2] < 80) & (overlay[..., 0] < 80)
    assert green[:240].any() and green[240:].any()
    hist = cv2.imread(str(out / "histograms.png"))[..., ::-1].astype(int)  # RGB
    assert hist.shape == (440, 1210, 3)  # 11 x 4 inches at 110 dpi
    # bars drawn in matplotlib's first colour: the O histogram blended at alpha 0.7 on
    # white (left panel), the per-class bars solid (right panel)
    blended = np.round(0.7 * np.array([31, 119, 180]) + 0.3 * 255)
    left, right = hist[:, :605], hist[:, 605:]
    assert (np.abs(left - blended).max(axis=2) <= 3).sum() > 200
    assert (np.abs(right - [31, 119, 180]).max(axis=2) <= 3).sum() > 200


def test_damaged_shard_is_named(reference, tmp_path, capsys):
    copy = tmp_path / "ds"
    shutil.copytree(reference, copy)
    shard = copy / "shard-00001.h5"
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    assert main([str(copy), "--out", str(tmp_path / "r")]) == 1
    captured = capsys.readouterr()
    assert "damaged shard" in captured.err and "shard-00001.h5: sha256 mismatch" in captured.err
    assert "**3 frames" in captured.out  # the whole shard is still counted


def test_histogram_bins_every_target_once_on_clipped_occlusion():
    """Targets with O below 0 (or exactly on an edge) land in exactly one bin, as in eval."""
    from sim.dataset.inspect import DatasetReport

    report = DatasetReport(target_occlusion=np.array(
        [-0.02, 0.0, 0.05, 0.3, 0.7999999999999999, 0.8, 0.95, 1.0, 1.01]))
    text = report.markdown()
    assert "| target O (in-frame, clipped to [0, 1]: 2) | count |" in text
    counts = dict(re.findall(r"^\| (\d\.\d-\d\.\d) \| (\d+) \|$", text, re.M))
    assert counts == {"0.0-0.1": "3", "0.1-0.2": "0", "0.2-0.3": "0", "0.3-0.4": "1",
                      "0.4-0.5": "0", "0.5-0.6": "0", "0.6-0.7": "0", "0.7-0.8": "1",
                      "0.8-0.9": "1", "0.9-1.0": "3"}


def test_sweep_defaults_to_resting_occluders_with_fallback(tmp_path, monkeypatch, capsys):
    """sim-sweep without --occluder: resting occluders; a level they cannot reach (forced
    here) is generated again with auto, the resting attempt kept; sweep.json and sim-inspect
    say which mode each level used and how many targets' frames used which occluder."""
    import json

    import sim.cli.sweep as sweep_cli
    import sim.generate.sweep
    from sim.dataset.instances import target_occlusion
    from sim.generate.sweep import FALLBACK_OUTSIDE, needs_fallback

    missed = {"n": 10, "within_tolerance": 1 - FALLBACK_OUTSIDE - 0.01}
    assert needs_fallback(missed, 0.3, 0.025)
    assert not needs_fallback(missed, 0.02, 0.025)  # a band from 0 needs no occluder
    assert not needs_fallback({"n": 10, "within_tolerance": 1 - FALLBACK_OUTSIDE}, 0.3, 0.025)
    decisions = [False, True]  # level 0.2 reached, level 0.3 not (then: reached)
    monkeypatch.setattr(sim.generate.sweep, "needs_fallback",
                        lambda *_: decisions.pop(0) if decisions else False)
    out = tmp_path / "sw"
    args = ["--objects", "drill", "--levels", "0.2,0.3", "--frames-per-level", "2",
            "--frames-per-shard", "2", "--views-per-scene", "2", "--distractors", "2:3",
            "--workers", "1", "--out", str(out)]
    assert sweep_cli.main(args) == 0
    info = json.loads((out / "sweep.json").read_text())
    assert [(e["dir"], e["occluder"]) for e in info["levels"]] == [("O_0.20", "resting"),
                                                                   ("O_0.30", "auto")]
    assert (out / "O_0.30-resting" / "manifest.json").exists()
    for e in info["levels"]:
        o, modes = target_occlusion(out / e["dir"], with_occluders=True)
        counts = e["achieved"]["occluders"]
        assert sum(counts.values()) == len(o) == 2
        assert counts == {m: int(np.count_nonzero(modes == m))
                          for m in ("none", "resting", "floating")}
        if e["occluder"] == "resting":
            assert counts["floating"] == 0
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("O_*/shard-*.h5")}
    assert sweep_cli.main(args) == 0  # resumes with each level's mode: nothing regenerated
    assert {p: p.stat().st_mtime_ns for p in out.glob("O_*/shard-*.h5")} == stamps
    assert main([str(out)]) == 0
    table = (out / "inspect" / "sweep.md").read_text()
    assert "| occluder mode | no occluder | resting | floating |" in table
    assert re.search(r"^\| 0\.20 \| 2 \|.*\| resting \| \d \| \d \| 0 \|$", table, re.M)
    assert re.search(r"^\| 0\.30 \| 2 \|.*\| auto \| \d \| \d \| \d \|$", table, re.M)
