"""sim-inspect: report, plots, integrity check."""

from __future__ import annotations

import shutil

import cv2
import h5py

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
    assert cv2.imread(str(out / "histograms.png")) is not None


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
