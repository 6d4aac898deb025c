"""sim-assets: list, export, show, and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from sim.assets import builtin_asset, load_catalog
from sim.assets.loader import model_symmetry, read_models_info
from sim.cli.assets import main
from sim.formats.bop_writer import write_models


def test_list_shows_the_catalogue(capsys):
    assert main(["list"]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| 0")]
    assert len(rows) >= 12
    drill = next(r for r in rows if "035_power_drill" in r)
    assert "| drill | 15 |" in drill and "none" in drill and "builtin" in drill
    assert len(rows) == 21 and any("| 037_scissors | scissors | 17 |" in r for r in rows)


@pytest.mark.parametrize("order", ["before", "after"])
def test_assets_flag_before_or_after_the_command(order, ycb_sample, capsys):
    flag = ["--assets", str(ycb_sample)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sample's missing textures
        assert main([*flag, "list"] if order == "before" else ["list", *flag]) == 0
    drill = next(r for r in capsys.readouterr().out.splitlines() if "035_power_drill" in r)
    assert str(ycb_sample / "models" / "035_power_drill") not in drill  # source is the folder
    assert drill.rstrip(" |").endswith(str(ycb_sample))


def test_export_writes_a_ycbv_models_folder(tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path)]) == 0
    info = json.loads((tmp_path / "models_info.json").read_text())
    assert info["052_extra_large_clamp"]["symmetry"]["kind"] == "discrete"
    mesh = trimesh.load(tmp_path / "035_power_drill" / "textured.obj", force="mesh")
    assert mesh.is_watertight
    np.testing.assert_allclose(np.sort(mesh.extents),
                               np.sort(builtin_asset("035_power_drill").extents), atol=1e-5)
    points = np.loadtxt(tmp_path / "011_banana" / "points.xyz")
    np.testing.assert_allclose(points, builtin_asset("011_banana").model_points, atol=1e-6)
    info = read_models_info(tmp_path)
    for name in load_catalog().names:  # every exported mesh survives trimesh's welding load
        mesh = trimesh.load(tmp_path / name / "textured.obj", force="mesh")
        assert mesh.is_watertight, name
        # models_info.json carries BOP's symmetry keys: loading the folder keeps each symmetry
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            sym = model_symmetry(name, 0, mesh, info, tmp_path / name / "textured.obj")
        assert sym.kind == builtin_asset(name).symmetry.kind, name
        assert len(sym.discrete) == len(builtin_asset(name).symmetry.discrete), name


def test_show_renders_the_object(tmp_path):
    out = tmp_path / "banana.png"
    assert main(["show", "banana", "--out", str(out)]) == 0
    img = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB).astype(int)
    assert img.shape == (300, 1600, 3)
    yellow = (img[..., 0] > 150) & (img[..., 1] > 120) & (img[..., 2] < 110)
    for tile in np.split(yellow, 4, axis=1):  # the banana is in every view
        assert tile.mean() > 0.01


def test_unknown_name_is_a_one_line_error(tmp_path, capsys):
    assert main(["show", "dril", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown object 'dril'" in err and "drill" in err
    assert not (tmp_path / "x.png").exists()


def test_listing_bop_models_prints_the_table_and_nothing_else(tmp_path):
    """V-HACD's usage text and pybullet's banner stay off the terminal (they went there once
    per model: 1,617 lines for a BOP export's 21 models); the class ids are unique."""
    models = tmp_path / "export" / "models"
    catalog = load_catalog()
    write_models(models, [catalog.get(n) for n in ("drill", "banana", "scissors")])
    (models / "class_names.json").unlink()  # not known as YCB-Video's: ids of their own
    env = {**os.environ, "ROTSIM_CACHE": str(tmp_path / "cache")}
    run = subprocess.run([str(Path(sys.executable).parent / "sim-assets"), "list", "--assets",
                          str(models)], capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0 and run.stderr == ""
    lines = run.stdout.splitlines()
    assert all(line.startswith("|") for line in lines) and len(lines) == 2 + 24
    ids = [int(line.split("|")[3]) for line in lines[2:]]
    assert sorted(ids) == list(range(1, 25))
    assert list((tmp_path / "cache" / "vhacd").glob("*.out"))  # V-HACD's output, kept
