"""learn-train: overfitting, exact resume after a kill, torchrun on CPU, YCB-Video training,
checkpoints and the prediction API."""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from learn.checkpoint import CheckpointError, load_checkpoint
from learn.cli import main as train_main
from learn.config import RECIPES, OptimiserConfig, TrainConfig
from learn.data import ShardSegments
from learn.distributed import World
from learn.models import build_model
from learn.predict import Predictor
from learn.rotations import geodesic_distance, rotvec_to_rotmat
from learn.segments import sample_points
from learn.train import (
    DeviceError,
    Run,
    build_datasets,
    learning_rate,
    resolve_device,
    validation_error_deg,
)

VENV_BIN = Path(sys.executable).parent


def read_losses(run: Path, column: str = "train_loss_deg") -> list[float]:
    with open(run / "metrics.csv") as fh:
        return [float(r[column]) for r in csv.DictReader(fh)]


@pytest.mark.parametrize("arch, segments, steps, lr", [
    ("pn", 32, 200, 0.008), ("dg", 32, 200, 0.003),
    pytest.param("pn", 64, 500, 0.008, marks=pytest.mark.slow),
    pytest.param("dg", 64, 500, 0.003, marks=pytest.mark.slow),
])
def test_overfits_real_segments_in_eval_mode(drill80, tmp_path, arch, segments, steps, lr):
    """A narrow copy of the model (width 0.25, 64 points) learns 32 (slow: 64) real segments:
    one full batch per step, a fixed step budget; the error is measured in eval mode."""
    config = TrainConfig.of(object="drill", out=str(tmp_path / arch), data=str(drill80),
                            arch=arch, epochs=steps, batch_size=segments, lr=lr,
                            points=64, width=0.25, val_fraction=0, limit=segments,
                            workers=0)
    run = Run.create(config)
    history = run.fit()
    assert history[0]["train_loss_deg"] > 60
    geodesic, _ = validation_error_deg(run.model, run.train_set, segments, run.world)
    print(f"\n{arch}: {geodesic:.2f} deg after {steps} steps (eval mode)")  # pytest -s shows it
    assert geodesic < 5.0
    # the same metric on uniformly random guesses of these labels: about 126.5 degrees
    truth = rotvec_to_rotmat(torch.stack([run.train_set[i][1] for i in range(segments)]))
    guesses = torch.from_numpy(Rotation.random(segments, random_state=0).as_matrix()).to(truth)
    random_deg = math.degrees(float(geodesic_distance(guesses, truth).mean()))
    assert 110 < random_deg < 140
    assert geodesic < random_deg / 20


TRAIN_ARGS = ["--object", "drill", "--arch", "pn", "--batch-size", "16", "--points", "64",
              "--width", "0.25", "--val-fraction", "0.5", "--workers", "0"]


def learn_train(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([str(VENV_BIN / "learn-train"), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_resume_after_kill_continues_exactly(drill80, tmp_path):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    common = [*TRAIN_ARGS, "--data", str(drill80), "--epochs", "4"]
    assert train_main([*common, "--out", str(whole)]) == 0
    proc = learn_train(*common, "--out", str(cut))
    while not (cut / "metrics.csv").exists() or len(read_losses(cut)) < 2:
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(read_losses(cut))
    assert done < 4, "the run ended before it could be killed"
    assert load_checkpoint(cut / "last.pt")["epoch"] == done
    assert train_main([*common, "--out", str(cut), "--resume"]) == 0
    assert read_losses(cut) == read_losses(whole)
    for name in ("last.pt", "best.pt"):
        a, b = load_checkpoint(whole / name)["model"], load_checkpoint(cut / name)["model"]
        assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("epochs", [1, pytest.param(3, marks=pytest.mark.slow)])
def test_torchrun_two_processes_match_one(drill80, tmp_path, epochs):
    """Two ranks, each with half of every global batch of 16 and batch norm synchronised,
    follow the one-process run. Epoch 1 agrees within 1e-3 degrees; later epochs (the slow
    run's 3) within 1%, because Adam amplifies float rounding: the one-process run itself, on
    1 thread instead of 2, moves by 0.15 degrees (0.2%) in epoch 2."""
    common = [*TRAIN_ARGS, "--data", str(drill80), "--epochs", str(epochs)]
    assert train_main([*common, "--out", str(tmp_path / "one")]) == 0
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(
        [str(VENV_BIN / "torchrun"), "--nproc_per_node=2", "--standalone", "-m", "learn.cli",
         *common, "--out", str(tmp_path / "two")], capture_output=True, text=True, env=env,
        timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    one, two = read_losses(tmp_path / "one"), read_losses(tmp_path / "two")
    assert len(two) == len(one) == epochs
    # each rank trained on half: all ranks together saw each epoch's 2 batches of 16 once
    assert read_losses(tmp_path / "two", "samples") == [32.0] * epochs
    assert abs(two[0] - one[0]) < 1e-3
    np.testing.assert_allclose(two, one, rtol=1e-2)


def test_refuses_to_overwrite_a_run_and_bad_flags(drill80, tmp_path, capsys):
    args = [*TRAIN_ARGS, "--data", str(drill80), "--epochs", "1", "--out", str(tmp_path / "r")]
    assert train_main(args) == 0
    before = (tmp_path / "r" / "last.pt").read_bytes()
    assert train_main(args) == 2
    assert "--out" in capsys.readouterr().err
    assert (tmp_path / "r" / "last.pt").read_bytes() == before
    assert train_main([*args, "--resume", "--lr", "0.1"]) == 2
    assert "other settings (lr)" in capsys.readouterr().err
    assert train_main([*args[:-1], str(tmp_path / "s"), "--batch-size", "4096"]) == 2
    assert "--batch-size 4096" in capsys.readouterr().err
    assert train_main([*args[:-1], str(tmp_path / "s"), "--occlusion", "x"]) == 2
    assert "--occlusion: expected LO:HI" in capsys.readouterr().err


def test_checkpoint_identity_and_prediction_api(drill80, tmp_path):
    out = tmp_path / "r"
    assert train_main([*TRAIN_ARGS, "--data", str(drill80), "--epochs", "2",
                       "--out", str(out)]) == 0
    ckpt = load_checkpoint(out / "best.pt")
    ds = ShardSegments(drill80, "drill")
    assert ckpt["object"]["points_hash"] == ds.asset.points_hash()
    assert ckpt["object"]["name"] == "035_power_drill" and ckpt["arch"] == "pn"
    assert ckpt["config"]["batch_size"] == 16 and ckpt["version"] == "0.1.0"
    assert ckpt["recipe"] == "stable" and ckpt["config"]["rotation_output"] == "6d"
    assert ckpt["config_hash"] == TrainConfig.from_dict(ckpt["config"]).hash()
    predictor = Predictor.load(out / "best.pt")
    segments = [ds.stored_points(i) - ds.items[i].pose[:3, 3] for i in range(4)]
    R1, R2 = predictor.predict(segments, seed=1), predictor.predict(segments, seed=1)
    assert R1.shape == (4, 3, 3) and np.array_equal(R1, R2)
    assert not np.array_equal(R1, predictor.predict(segments, seed=2))
    np.testing.assert_allclose(R1 @ R1.transpose(0, 2, 1), np.tile(np.eye(3), (4, 1, 1)),
                               atol=1e-5)
    # the same as the network built from the checkpoint by hand, on the same sampled points
    model = build_model("pn", output="6d", width=0.25, fused=False)  # the direct form
    model.load_state_dict(ckpt["model"])
    model.eval()
    points = np.stack([sample_points(s, 64, np.random.default_rng([1, i]))
                       for i, s in enumerate(segments)]).astype(np.float32)
    with torch.no_grad():
        expected = model.to_rotmat(model(torch.from_numpy(points))).double().numpy()
    np.testing.assert_allclose(R1, expected, atol=1e-6)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="junk.pt: not a readable checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")


def test_learning_rate_warm_up_and_cosine():
    c = OptimiserConfig(lr=1.0, epochs=4, warmup_epochs=1, schedule="cosine")
    rates = [learning_rate(c, step, 10) for step in range(40)]
    np.testing.assert_allclose(rates[:10], np.arange(1, 11) / 10)  # linear warm-up
    assert rates[10] == 1.0
    assert rates[25] == pytest.approx(0.5)  # half way through the 30 decay steps
    assert rates[39] == pytest.approx(0.5 * (1 + np.cos(np.pi * 29 / 30)))
    constant = OptimiserConfig(lr=0.008, warmup_epochs=0, schedule="constant")
    assert {learning_rate(constant, s, 7) for s in range(100)} == {0.008}
    assert RECIPES["paper"]["schedule"] == "constant" and RECIPES["paper"]["lr"] == 0.008


def test_failures_have_their_own_types(drill80, tmp_path, capsys):
    if not torch.cuda.is_available():
        with pytest.raises(DeviceError, match="--device cuda: no CUDA device"):
            resolve_device("cuda", World())
        assert train_main([*TRAIN_ARGS, "--data", str(drill80), "--epochs", "1", "--device",
                           "cuda", "--out", str(tmp_path / "gpu")]) == 2
        assert "DeviceError: --device cuda" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "manifest.json").write_text('{"config": {}}')  # no shard list
    assert train_main([*TRAIN_ARGS, "--data", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "manifest.json" in err and "shards" in err
    with pytest.raises(SystemExit) as exit_info:  # a typo in a mode: argparse names the flag
        train_main([*TRAIN_ARGS, "--data", str(drill80), "--schedule", "cosin", "--out", "o"])
    assert exit_info.value.code == 2
    assert "--schedule: invalid choice: 'cosin'" in capsys.readouterr().err


def test_trains_on_the_ycbv_fixture(ycbv_fixture, tmp_path):
    root, _ = ycbv_fixture
    out = tmp_path / "ycbv_run"
    assert train_main(["--ycbv", str(root), "--with-syn", "--object", "banana",
                       "--batch-size", "2", "--points", "32", "--width", "0.25",
                       "--val-fraction", "0", "--epochs", "2", "--workers", "0",
                       "--out", str(out)]) == 0
    assert len(read_losses(out)) == 2
    assert load_checkpoint(out / "last.pt")["object"]["asset_source"].startswith("ycbv:")


def test_more_data_mixes_datasets_in_one_frame_and_keeps_old_hashes(drill80, reference,
                                                                     tmp_path, capsys):
    """--more-data: both datasets' training shards in one run (and their validation shards
    in validation); the hash of a run without it is what it was before the flag existed (the
    shipped weights' config and hash were written by the code before it)."""
    from learn.weights import WEIGHTS_DIR, load_model_file

    one = TrainConfig.of(object="drill", out="o", data=str(drill80), val_fraction=0.5)
    two = TrainConfig.of(object="drill", out="o", data=str(drill80), more_data=[str(reference)],
                         val_fraction=0.5)
    (a, va), (b, vb) = build_datasets(one), build_datasets(two)
    extra_train, extra_val = build_datasets(TrainConfig.of(object="drill", out="o",
                                                           data=str(reference), val_fraction=0.5))
    assert len(b) == len(a) + len(extra_train) and len(vb) == len(va) + len(extra_val)
    assert b[(1, len(a))][2]["source"] == extra_train[(1, 0)][2]["source"]
    assert one.hash() != two.hash()
    shipped = load_model_file(WEIGHTS_DIR / "pn_drill.pt")
    assert TrainConfig.from_dict(shipped["config"]).hash() == shipped["config_hash"]
    assert train_main([*TRAIN_ARGS, "--data", str(drill80), "--more-data", str(reference),
                       "--epochs", "1", "--out", str(tmp_path / "r")]) == 0
    assert train_main(["--ycbv", "x", "--more-data", str(reference), "--object", "drill",
                       "--out", str(tmp_path / "y")]) == 2
    assert "--more-data: goes with --data" in capsys.readouterr().err


def test_a_tensorflow_dgcnn_run_is_rebuilt_as_one_by_the_predictor(drill80, tmp_path):
    out = tmp_path / "tf"
    assert train_main(["--data", str(drill80), "--object", "drill", "--arch", "dg",
                       "--dgcnn", "tensorflow", "--batch-size", "16", "--points", "64",
                       "--width", "0.25", "--epochs", "1", "--workers", "0", "--out",
                       str(out)]) == 0
    predictor = Predictor.load(out / "best.pt")
    assert [e.centre.out_features for e in predictor.model.edges] == [16, 16, 16, 32]
    assert predictor.config["dgcnn"] == "tensorflow"
