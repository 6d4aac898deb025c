"""sim-generate: determinism, resume after SIGKILL, damaged shards, config checks, Ray."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from sim.cli.generate import main
from sim.core.errors import ConfigError
from sim.dataset.shards import ShardError, check_shard, open_shard
from sim.generate.config import build_config
from sim.generate.driver import process_alive
from tests.conftest import TINY, generate


def arrays(out: Path) -> dict[str, np.ndarray]:
    """Every dataset of every shard, keyed by shard/name."""
    data = {}
    for path in sorted(out.glob("shard-*.h5")):
        with h5py.File(path, "r") as h5:
            names: list[str] = []
            h5.visit(names.append)
            data.update({f"{path.name}/{n}": h5[n][()] for n in names
                         if isinstance(h5[n], h5py.Dataset)})
    return data


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_dataset_follows_the_shard_contract(reference):
    manifest = json.loads((reference / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["frames"] == 6
    assert [s["name"] for s in manifest["shards"]] == ["shard-00000.h5", "shard-00001.h5"]
    assert manifest["gl_renderer"] and manifest["versions"]["pybullet"]
    with open_shard(reference / "shard-00001.h5") as h5:
        assert h5["rgb"].shape == (3, 480, 640, 3) and h5["depth"].dtype == np.uint16
        assert h5["rgb"].chunks == (1, 480, 640, 3)
        table = h5["instances"]
        frames = table["frame"][:]
        assert set(frames) == {0, 1, 2}
        for f in range(3):  # every frame shows a target; rows match the instance image
            rows = np.flatnonzero(frames == f)
            assert table["is_target"][rows].any()
            instance = h5["instance"][f]
            for r, iid in zip(rows, table["instance_id"][rows]):
                assert table["visible_px"][r] == np.count_nonzero(instance == iid)
        # points: back-projections of the target's visible depth pixels, camera frame
        offsets, pts = table["points_offsets"][:], table["points"][:]
        r = int(np.flatnonzero(table["is_target"][:])[0])
        seg = pts[offsets[r]:offsets[r + 1]]
        assert 0 < len(seg) <= 2048
        K = h5["K"][frames[r]]  # the frame's own camera (shard contract 2)
        uv = seg[:, :2] / seg[:, 2:] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        f, iid = frames[r], table["instance_id"][r]
        u, v = np.round(uv).astype(int).T
        assert np.mean(h5["instance"][f][v, u] == iid) > 0.99


def test_the_driver_starts_without_the_mesh_and_render_libraries():
    """sim-generate's driver lists and resolves the catalogue without building meshes, so its
    imports leave out trimesh, scipy, manifold3d, pyrender, OpenGL and pybullet (its workers
    import them); pyrender's interactive viewer (pyglet) is left out everywhere."""
    heavy = ("trimesh", "scipy", "manifold3d", "pyrender", "OpenGL", "pybullet", "pyglet")
    code = ("import sys, sim.cli.generate; print(' '.join(m for m in {heavy!r} if m in "
            "sys.modules)); import sim.render.renderer; print('pyglet' in sys.modules)")
    run = subprocess.run([sys.executable, "-c", code.format(heavy=heavy)], capture_output=True,
                         text=True, check=True)
    assert run.stdout.split("\n")[:2] == ["", "False"], run.stdout


def test_same_seed_same_arrays_other_seed_other_arrays(reference, tmp_path):
    assert generate(tmp_path / "again") == 0
    assert_same(arrays(reference), arrays(tmp_path / "again"))
    assert generate(tmp_path / "other", "--seed", "1") == 0
    other = arrays(tmp_path / "other")
    assert not np.array_equal(other["shard-00000.h5/depth"], arrays(reference)[
        "shard-00000.h5/depth"])


def shard_1_half_written(out: Path) -> bool:
    """Shard 0 done, shard 1's HDF5 file not yet renamed into place, its temporary there."""
    return ((out / "shard-00000.json").exists() and not (out / "shard-00001.h5").exists()
            and bool(list(out.glob(".shard-00001.*.tmp"))))


def test_sigkill_then_resume_gives_the_uninterrupted_dataset(reference, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "sim.cli.generate", *TINY, "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # its own group: driver and worker
    deadline = time.time() + 120
    while proc.poll() is None and time.time() < deadline:
        if shard_1_half_written(out):
            os.killpg(proc.pid, signal.SIGSTOP)  # freeze both, then look again
            if shard_1_half_written(out):
                break
            os.killpg(proc.pid, signal.SIGCONT)
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail(f"sim-generate never had shard 1 half written (exit {proc.poll()})")
    os.kill(proc.pid, signal.SIGKILL)  # the driver only: its worker must die with it
    with contextlib.suppress(ProcessLookupError):  # the worker may be gone already
        os.killpg(proc.pid, signal.SIGCONT)
    proc.wait()
    time.sleep(1.0)
    assert not (out / "shard-00001.json").exists()
    writers = [int(t.name.split(".")[2]) for t in out.glob(".shard-*.tmp")]
    assert writers and not any(process_alive(pid) for pid in writers)  # died with the driver
    assert generate(out) == 0
    assert_same(arrays(reference), arrays(out))
    assert not list(out.glob(".*.tmp"))


def test_truncated_shard_is_detected_and_regenerated(reference, tmp_path):
    out = tmp_path / "trunc"
    assert generate(out) == 0
    shard = out / "shard-00001.h5"
    with open(shard, "r+b") as fh:
        fh.truncate(shard.stat().st_size // 2)
    assert "truncated" in check_shard(shard, 3).reason
    assert generate(out) == 0
    assert check_shard(shard, 3).ok
    assert_same(arrays(reference), arrays(out))


def test_corrupt_shard_fails_with_its_path_while_others_read(reference, tmp_path):
    bad = tmp_path / "shard-00000.h5"
    bad.write_bytes(b"\x89HDF\r\n" + os.urandom(1000))
    with pytest.raises(ShardError, match=r"shard-00000.h5: cannot open shard"):
        open_shard(bad)
    with open_shard(reference / "shard-00001.h5") as h5:
        assert h5["depth"].shape[0] == 3


def test_other_config_against_existing_folder_fails_clearly(reference, capsys):
    before = {p.name: p.stat().st_mtime_ns for p in reference.iterdir()}
    assert main([*TINY, "--out", str(reference), "--distractors", "1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another config" in err[0] and "distractors" in err[0]
    assert {p.name: p.stat().st_mtime_ns for p in reference.iterdir()} == before


def test_more_frames_extends_the_dataset(reference, tmp_path):
    out = tmp_path / "ext"
    assert main([*TINY[:2], "--frames", "3", *TINY[4:], "--out", str(out)]) == 0
    assert generate(out) == 0  # 3 -> 6 frames: shard 1 added, shard 0 kept
    assert_same(arrays(reference), arrays(out))


def test_bad_flags_are_one_line_errors(tmp_path, capsys):
    assert main([*TINY, "--out", str(tmp_path / "x"), "--objects", "dril"]) == 2
    assert "unknown object 'dril'" in capsys.readouterr().err
    assert main([*TINY, "--out", str(tmp_path / "x"), "--modalities", "rgb,heat"]) == 2
    assert "--modalities: expected some of" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_config_file_with_flags_overriding(tmp_path):
    path = tmp_path / "gen.yaml"
    path.write_text("objects: [banana, drill]\nframes: 40\ndistractors: [1, 2]\nseed: 3\n")
    from sim.generate.config import load_config_file

    config = build_config(load_config_file(path), {"frames": 10, "seed": None})
    assert config.objects == ("banana", "drill") and config.frames == 10 and config.seed == 3
    assert config.distractors == (1, 2)
    assert config.hash() == build_config({}, {"objects": "banana,drill", "seed": 3,
                                              "distractors": "1:2", "frames": 99}).hash()
    path.write_text("frame: 3\n")
    with pytest.raises(ConfigError, match="unknown option"):
        load_config_file(path)
    path.write_text("distractors: 1:2\n")  # YAML 1.1 reads this as the integer 62
    with pytest.raises(ConfigError, match="quoted in YAML"):
        build_config(load_config_file(path), {})


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs (needs root and mount); skipped where it cannot be made."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mnt)],
                          capture_output=True)
    if made.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=False)


def test_disk_full_is_a_clear_error_and_complete_shards_stay(small_disk, capsys):
    out = small_disk / "ds"
    code = main([*TINY[:2], "--frames", "60", "--frames-per-shard", "10",
                 "--views-per-scene", "5", "--workers", "1", "--out", str(out)])
    assert code == 1
    err = capsys.readouterr().err
    assert "disk full writing to" in err and "rerun the same command to resume" in err
    complete = sorted(out.glob("shard-*.json"))
    assert complete and all(check_shard(p.with_suffix(".h5"), 10).ok for p in complete)
    assert not list(out.glob(".*.tmp"))


@pytest.mark.slow  # a Ray cluster's start-up, as test_backends.py's Ray test (slow too)
def test_ray_backend_gives_the_local_dataset(reference, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    assert generate(out, "--backend", "ray") == 0
    assert_same(arrays(reference), arrays(out))


def test_the_depth_noise_model_is_recorded_in_the_manifest_and_shards(reference, tmp_path):
    from sim.annotate.depth_models import describe

    assert json.loads((reference / "manifest.json").read_text())["depth_noise_model"] == {
        "name": "none", "params": {}}
    out = tmp_path / "sl"
    assert generate(out, "--frames", "4", "--depth-noise", "structured-light") == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["depth_noise"] == "structured-light"
    assert manifest["depth_noise_model"] == describe("structured-light")
    assert manifest["depth_noise_model"]["params"]["baseline_right_m"] > 0
    with open_shard(out / "shard-00000.h5") as h5, \
            open_shard(reference / "shard-00000.h5") as ref:
        assert json.loads(h5.attrs["depth_noise_model"]) == manifest["depth_noise_model"]
        np.testing.assert_array_equal(h5["instance"][()], ref["instance"][()])  # same views
        assert (h5["depth"][()] == 0).sum() > (ref["depth"][()] == 0).sum()  # bands, holes
