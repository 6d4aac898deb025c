"""Released weights: half precision, the recipe and data recorded, damage refused by name."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from eval.cli import main as eval_main
from eval.metrics import rotation_error_deg
from learn.checkpoint import CheckpointError, load_checkpoint
from learn.predict import Predictor
from learn.weights import (
    FORMAT,
    export_weights,
    file_sha256,
    is_statistic,
    load_model_file,
    pretrained_name,
    pretrained_path,
    tensors_digest,
)


@pytest.fixture(scope="module", params=["pn", "dg"])
def exported(request, tiny_runs, drill80, tmp_path_factory):
    """(checkpoint, weights file) of one tiny run."""
    out = tmp_path_factory.mktemp("weights") / f"{request.param}_drill.pt"
    export_weights(tiny_runs[request.param], drill80, out)
    return tiny_runs[request.param], out


def test_weights_are_half_precision_with_statistics_in_float32(exported):
    ckpt_path, path = exported
    raw = torch.load(path, weights_only=True)
    ckpt = load_checkpoint(ckpt_path)
    assert raw["format"] == FORMAT and "optimizer" not in raw
    assert raw["model"].keys() == ckpt["model"].keys()
    for name, t in raw["model"].items():
        src = ckpt["model"][name]
        if not src.is_floating_point():
            assert t.dtype == src.dtype and torch.equal(t, src)
        elif is_statistic(name):
            assert t.dtype == torch.float32 and torch.equal(t, src)
        else:  # float16 rounding: relative 2**-11 for normal numbers
            assert t.dtype == torch.float16
            assert torch.allclose(t.float(), src, rtol=2 ** -11, atol=2 ** -24)
    assert raw["tensors_sha256"] == tensors_digest(raw["model"])


def test_weights_record_recipe_object_points_and_training_data(exported, drill80):
    ckpt_path, path = exported
    raw, ckpt = torch.load(path, weights_only=True), load_checkpoint(ckpt_path)
    manifest = json.loads((drill80 / "manifest.json").read_text())
    assert raw["training_data"] == {
        "name": drill80.name, "seed": manifest["config"]["seed"],
        "config_hash": manifest["config_hash"], "frames": manifest["frames"],
        "git_revision": manifest.get("git_revision")}
    for key in ("config", "config_hash", "recipe", "arch"):
        assert raw[key] == ckpt[key]
    assert raw["config"]["points"] == 64 and raw["epochs"] == len(ckpt["history"]) == 1
    assert raw["object"]["name"] == "035_power_drill"
    assert torch.equal(raw["object"]["points"], ckpt["object"]["points"])


def test_half_precision_predictions_agree_with_float32(exported):
    """The file's predictions (float16 weights, computed in float32) against the checkpoint's
    on 32 random segments: within 0.5 degree (measured: under 0.05 for these tiny nets)."""
    ckpt_path, path = exported
    rng = np.random.default_rng(0)
    segments = [rng.normal(scale=0.05, size=(200, 3)) for _ in range(32)]
    full, half = Predictor.load(ckpt_path), Predictor.load(path)
    assert half.identity == full.identity
    R_full, R_half = full.predict(segments, seed=1), half.predict(segments, seed=1)
    assert rotation_error_deg(R_half, R_full).max() < 0.5


def test_a_damaged_or_truncated_file_is_refused_by_name(exported, tmp_path):
    _, path = exported
    data = bytearray(path.read_bytes())
    # one byte in the middle of the largest tensor's storage (torch zips tensors uncompressed)
    raw = torch.load(path, weights_only=True)
    big = max(raw["model"].values(), key=lambda t: t.numel()).numpy().tobytes()
    start = bytes(data).find(big[:64])
    assert start > 0
    data[start + len(big) // 2] ^= 0x55
    damaged = tmp_path / "damaged.pt"
    damaged.write_bytes(bytes(data))
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    for bad, why in ((damaged, r"damaged \(its tensors' sha256 differs"),
                     (truncated, "truncated or damaged")):
        with pytest.raises(CheckpointError, match=f"{bad.name}: .*{why}"):
            load_model_file(bad)


def test_eval_run_refuses_a_damaged_file_in_one_line(exported, drill80, tmp_path, capsys):
    _, path = exported
    bad = tmp_path / "cut.pt"
    bad.write_bytes(path.read_bytes()[:1000])
    assert eval_main(["--checkpoint", str(bad), "--data", str(drill80), "--object", "drill",
                      "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cut.pt" in err and "Traceback" not in err


def test_pretrained_names_map_to_files_and_bad_ones_are_refused(tmp_path):
    for stem in ("pn_drill", "dg_clamp_sym", "pn_drill_sl", "pn_drill_scan_sl"):
        (tmp_path / f"{stem}.pt").write_bytes(b"x")
    assert pretrained_path("pn:drill", tmp_path) == tmp_path / "pn_drill.pt"
    assert pretrained_path("dg:clamp-sym", tmp_path) == tmp_path / "dg_clamp_sym.pt"
    assert pretrained_path("pn:drill-sl", tmp_path) == tmp_path / "pn_drill_sl.pt"
    assert pretrained_path("pn:drill-scan-sl", tmp_path) == tmp_path / "pn_drill_scan_sl.pt"
    shipped = "shipped: dg:clamp-sym, pn:drill, pn:drill-scan-sl, pn:drill-sl"
    for bad in ("pn_drill", "pn:drill_sl", "pn:drill-scan", "pn:drill-sl-sym"):
        with pytest.raises(CheckpointError, match=rf"'{bad}': expected ARCH:OBJECT\[-VARIANT\], "
                                                  rf"VARIANT one of sym, sl, scan-sl.*{shipped}"):
            pretrained_path(bad, tmp_path)
    with pytest.raises(CheckpointError, match="no .*dg_drill.pt"):
        pretrained_path("dg:drill", tmp_path)
    with pytest.raises(CheckpointError, match=f"no .*dg_drill_sl.pt.*{shipped}"):
        pretrained_path("dg:drill-sl", tmp_path)
    assert [pretrained_name(s) for s in ("pn_drill", "dg_clamp_sym", "pn_drill_scan_sl")] == [
        "pn:drill", "dg:clamp-sym", "pn:drill-scan-sl"]


def test_file_sha256_is_that_of_the_bytes(tmp_path):
    f = tmp_path / "f"
    f.write_bytes(b"abc")
    assert file_sha256(f) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
