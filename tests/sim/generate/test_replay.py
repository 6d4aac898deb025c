"""Replaying a scene file: the same poses and instance tables, here and under other numpy,
libm, OpenBLAS and llvmpipe code paths (docs/design.md, "Scenes that travel")."""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from sim.cli.generate import main
from sim.dataset.scene_file import FILE_NAME, read_scene_file
from sim.generate.replay import replay_config

#: switches that change which machine code runs, as another CPU would: glibc's libm without its
#: FMA/AVX2 variants (changes pybullet's settle, so a fresh generation differs), numpy's
#: dispatch, OpenBLAS's kernels, llvmpipe's vector width and instruction set
OTHER_CPU = {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX",
             "NPY_DISABLE_CPU_FEATURES": "X86_V3", "OPENBLAS_CORETYPE": "Prescott",
             "LP_NATIVE_VECTOR_WIDTH": "128", "GALLIUM_OVERRIDE_CPU_CAPS": "sse4.1"}
#: instance columns that do not come from pixels: identical on any machine
EXACT = ("frame", "instance_id", "class_id", "pose", "is_target", "occlusion_target",
         "attempts", "placed_occluder", "floating_occluder", "left_bin")
ARGS = ["--objects", "drill", "--frames", "6", "--frames-per-shard", "3", "--views-per-scene",
        "2", "--workers", "1", "--camera", "ycbv", "--occlusion-dist", "uniform:0.2:0.8",
        "--depth-noise", "--shading", "realistic"]


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("replay") / "made"
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


def replay(scenes: Path, out: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sim.cli.generate", "--scenes", str(scenes),
                           "--out", str(out), "--workers", "1"], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=600)


def arrays(out: Path) -> dict[str, np.ndarray]:
    data = {}
    for path in sorted(out.glob("shard-*.h5")):
        with h5py.File(path, "r") as h5:
            for name in ("rgb", "depth", "instance", "K"):
                data[f"{path.name}/{name}"] = h5[name][()]
            data[f"{path.name}/camera"] = h5["camera"][()]
            for name, column in h5["instances"].items():
                data[f"{path.name}/instances/{name}"] = column[()]
    return data


def test_a_dataset_keeps_its_scenes_in_a_small_file(made):
    scenes = read_scene_file(made / FILE_NAME)
    assert [v.frame for s in scenes.scenes for v in s.views] == list(range(6))
    assert scenes.header["frames"] == 6 and scenes.header["frames_per_shard"] == 3
    assert (made / FILE_NAME).stat().st_size < 4096 * len(scenes.scenes)
    with h5py.File(made / "shard-00000.h5", "r") as h5:
        first = h5["instances"]
        rows = first["frame"][:] == 0
        view = scenes.scenes[0].views[0]
        # the stored pose of each object: its recorded world pose seen from the recorded camera
        expected = np.linalg.inv(view.T_world_cam) @ scenes.scenes[0].poses
        n = len(scenes.scenes[0].names)
        np.testing.assert_allclose(first["pose"][rows][:n], expected, atol=1e-6)
        assert h5["camera"][0].decode() == view.camera


def test_replaying_here_gives_the_same_arrays_and_the_same_scene_file(made, tmp_path):
    run = replay(made / FILE_NAME, tmp_path / "again")
    assert run.returncode == 0, run.stderr
    a, b = arrays(made), arrays(tmp_path / "again")
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert (made / FILE_NAME).read_bytes() == (tmp_path / "again" / FILE_NAME).read_bytes()


def test_replaying_as_on_another_cpu_changes_pixels_only(made, tmp_path):
    run = replay(made / FILE_NAME, tmp_path / "other", OTHER_CPU)
    assert run.returncode == 0, run.stderr
    a, b = arrays(made), arrays(tmp_path / "other")
    for key in a:
        if key.split("/")[-1] in (*EXACT, "K", "camera"):
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        elif key.endswith("/occlusion") or key.endswith("/occlusion_trunc"):
            assert np.max(np.abs(a[key] - b[key])) <= 0.005, key
    # while the same command, simulated afresh under the switches, settles other poses (where
    # they change libm: on an x86-64 CPU with FMA)
    if not libm_changes_under(OTHER_CPU):
        pytest.skip("the switches leave libm as it is on this CPU")
    fresh = subprocess.run([sys.executable, "-m", "sim.cli.generate", *ARGS, "--out",
                            str(tmp_path / "fresh")], capture_output=True, text=True,
                           env={**os.environ, **OTHER_CPU}, timeout=600)
    assert fresh.returncode == 0, fresh.stderr
    poses = "shard-00000.h5/instances/pose"
    assert not np.array_equal(arrays(tmp_path / "fresh")[poses], a[poses])


def test_a_replay_has_the_config_its_file_records(made, tmp_path):
    config = replay_config(made / FILE_NAME, tmp_path / "r", workers=2, compression="lzf")
    header = read_scene_file(made / FILE_NAME).header
    assert config.hash() == header["config_hash"]
    assert json.loads(json.dumps(config.data_config())) == header["config"]
    assert (config.workers, config.compression, config.frames) == (2, "lzf", 6)


def libm_changes_under(env: dict) -> bool:
    probe = [sys.executable, "-c", "import math, hashlib; print(hashlib.sha256(repr("
             "[math.sin(k * 0.0137) for k in range(200000)]).encode()).hexdigest())"]
    runs = [subprocess.run(probe, capture_output=True, text=True, check=True,
                           env={**os.environ, **e}).stdout for e in ({}, env)]
    return runs[0] != runs[1]


def test_a_replay_and_a_simulation_never_share_a_folder(made, tmp_path, capsys):
    # the same config hash: a replay into the simulated folder would keep its shards
    assert main(["--scenes", str(made / FILE_NAME), "--out", str(made)]) == 2
    assert "holds a dataset simulated; this run's would be a replay" in capsys.readouterr().err
    replayed = tmp_path / "replayed"
    assert replay(made / FILE_NAME, replayed).returncode == 0
    assert main([*ARGS, "--out", str(replayed)]) == 2
    assert "holds a dataset a replay of the scene file" in capsys.readouterr().err
    manifest = json.loads((replayed / "manifest.json").read_text())
    assert manifest["replayed_from"]["file"] == str((made / FILE_NAME).resolve())


def tampered(made: Path, tmp_path: Path, change) -> Path:
    lines = gzip.open(made / FILE_NAME, "rt").read().splitlines()
    header = json.loads(lines[0])
    change(header)
    path = tmp_path / "tampered.jsonl.gz"
    with gzip.open(path, "wt") as fh:
        fh.write("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    return path


def test_a_scene_file_of_other_models_is_refused_naming_the_object(made, tmp_path, capsys):
    path = tampered(made, tmp_path, lambda h: h["models"].update({"035_power_drill": "0" * 16}))
    assert main(["--scenes", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "035_power_drill" in err and "digest" in err
    assert not (tmp_path / "out" / "shard-00000.h5").exists()


def test_a_scene_file_with_an_object_not_installed_is_refused(made, tmp_path, capsys):
    path = tampered(made, tmp_path, lambda h: h["models"].update({"999_teapot": "0" * 16}))
    assert main(["--scenes", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "999_teapot is not installed" in capsys.readouterr().err


def test_data_options_beside_a_scene_file_are_refused(made, tmp_path, capsys):
    assert main(["--scenes", str(made / FILE_NAME), "--out", str(tmp_path / "o"),
                 "--seed", "3"]) == 2
    assert "--seed is the scene file's to decide" in capsys.readouterr().err
    assert main(["--scenes", str(made / FILE_NAME)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["--scenes", str(tmp_path / "none.jsonl.gz"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
