"""YCB-Video: the reader on a fixture in the exact format, O by rendering, export round trip."""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
import scipy.io

from sim.cli.export import main as export_main
from sim.dataset.shards import open_shard
from sim.formats.ycbv_occlusion import cache_path, occlusion_table
from sim.formats.ycbv_reader import YCBVError, YCBVideo, read_meta, read_posecnn
from tests.ycbv_fixture import KEYFRAMES


@pytest.fixture(scope="module")
def ycbv(ycbv_fixture):
    root, truth = ycbv_fixture
    return YCBVideo(root), truth


@pytest.fixture(autouse=True)
def own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))


def test_lists_and_frames_read_back(ycbv):
    data, truth = ycbv
    assert data.frame_list("keyframe") == KEYFRAMES
    assert data.frame_list("train") == ["0048/000002", "0060/000001"]
    assert data.frame_list("data_syn") == ["data_syn/000001"]
    for fid in [*KEYFRAMES, "data_syn/000001"]:
        frame = data.read_frame(fid)
        np.testing.assert_allclose(frame.K, truth["K"][fid])
        assert sorted(frame.class_ids) == sorted(truth["poses"][fid])
        for cid, T in truth["poses"][fid].items():
            np.testing.assert_allclose(frame.pose_of(cid), T, atol=1e-12)
        assert frame.depth.dtype == np.float32 and frame.factor_depth == 10000
        assert frame.color.shape == (480, 640, 3) and frame.label.dtype == np.uint8
    assert data.read_frame("0060/000001").K[0, 0] == pytest.approx(1077.836)  # camera 2


def test_single_object_meta_is_3x4(ycbv):
    data, _ = ycbv
    raw = scipy.io.loadmat(data.frame_paths("0048/000002")[3])
    assert raw["poses"].shape == (3, 4)  # as MATLAB saves N = 1
    assert read_meta(data.frame_paths("0048/000002")[3])["poses"].shape == (1, 4, 4)


def test_posecnn_results(ycbv):
    data, truth = ycbv
    result = read_posecnn(data.root / "results_PoseCNN_RSS2018", 0)
    assert list(result.class_ids) == [15, 10]
    np.testing.assert_allclose(result.pose_of(15), truth["posecnn"]["0048/000001"][15],
                               atol=1e-9)
    np.testing.assert_allclose(result.pose_of(10, icp=True), truth["poses"]["0048/000001"][10],
                               atol=1e-9)
    assert result.labels.shape == (480, 640) and (result.labels == 15).any()
    with pytest.raises(YCBVError, match="000007.mat: PoseCNN result not found"):
        read_posecnn(data.root / "results_PoseCNN_RSS2018", 7)


def test_occlusion_by_rendering_matches_the_construction(ycbv):
    """The keyframes alternate cameras (the banana in camera 1, then in camera 2): each frame
    is rendered with its own intrinsics, every model in every renderer."""
    data, truth = ycbv
    table = occlusion_table(data, KEYFRAMES, progress=False)
    o = {(f, r["class_id"]): r["occlusion"] for f, rows in table.items() for r in rows}
    assert o["0048/000001", 15] == pytest.approx(truth["drill_occlusion"], abs=0.02)
    for unoccluded in [("0048/000001", 10), ("0060/000001", 10), ("0060/000001", 2),
                       ("0048/000002", 15)]:
        assert o[unoccluded] == pytest.approx(0.0, abs=0.005)  # wrong intrinsics: far off
    assert o["0050/000001", 20] == pytest.approx(truth["clamp_occlusion"], abs=0.005)
    assert o["0050/000001", 20] < -0.05
    assert o["0061/000001", 15] == pytest.approx(truth["tiny_occlusion"], abs=1e-4)
    banana = next(r for r in table["0061/000001"] if r["class_id"] == 10)
    assert banana["visible_px"] == 0 and banana["full_px"] > 1000
    assert json.loads(cache_path(data.root).read_text()).keys() == set(KEYFRAMES)
    assert occlusion_table(data, KEYFRAMES, progress=False) == table  # from the cache


def test_missing_inputs_name_the_first_path_and_count(ycbv, tmp_path):
    data, _ = ycbv
    with pytest.raises(YCBVError, match="--ycbv .*nowhere: no such folder"):
        YCBVideo(tmp_path / "nowhere")
    with pytest.raises(YCBVError, match="image_sets/test.txt: frame list not found"):
        data.frame_list("test")
    with pytest.raises(YCBVError, match=r"0099/000001-color.png: missing \(2 of 3 frames"):
        data.check_frames(["0048/000001", "0099/000001", "0099/000002"])
    kept, skipped = data.frames_with(KEYFRAMES, 15)
    assert kept == ["0048/000001", "0048/000002", "0061/000001"] and skipped == 2


def test_export_round_trip(reference, tmp_path):
    out = tmp_path / "ycbv"
    assert export_main(["--format", "ycbv", str(reference), str(out)]) == 0
    data = YCBVideo(out)
    ids = data.frame_list("train") + data.frame_list("keyframe")
    assert len(ids) == 6 and data.frame_list("keyframe") == [f"0000/{i:06d}" for i in
                                                              range(1, 7)]
    table = occlusion_table(data, ids, progress=False)
    for k in range(2):
        with open_shard(reference / f"shard-{k:05d}.h5") as h5:
            t = {n: h5["instances"][n][:] for n in ("frame", "class_id", "pose", "visible_px",
                                                     "occlusion", "instance_id")}
            for f in range(3):
                fid = f"0000/{3 * k + f + 1:06d}"
                frame = data.read_frame(fid)
                rows = np.flatnonzero((t["frame"] == f) & (t["visible_px"] > 0))
                assert sorted(frame.class_ids) == sorted(t["class_id"][rows])
                lut = np.zeros(256, np.uint8)
                lut[t["instance_id"][rows]] = t["class_id"][rows]
                np.testing.assert_array_equal(frame.label, lut[h5["instance"][f]])
                np.testing.assert_allclose(frame.depth, h5["depth"][f] * 1e-4, atol=1e-7)
                occ = {r["class_id"]: r["occlusion"] for r in table[fid]}
                for r in rows:
                    np.testing.assert_allclose(frame.pose_of(t["class_id"][r]), t["pose"][r],
                                               atol=1e-6)
                    assert occ[t["class_id"][r]] == pytest.approx(t["occlusion"][r], abs=2e-3)


def test_inspect_compares_real_and_synthetic_occlusion(ycbv, reference, tmp_path, capsys):
    """One rule on both sides: an instance with no visible pixel has no O and is counted
    under "no pixels"; O is clipped to [0, 1] (counted)."""
    from sim.cli.inspect import main as inspect_main

    data, truth = ycbv
    synthetic = tmp_path / "ds"
    shutil.copytree(reference, synthetic)
    with h5py.File(synthetic / "shard-00000.h5", "r+") as h5:
        visible = h5["instances/visible_px"]
        drills = np.flatnonzero(h5["instances/class_id"][:] == 15)
        hidden = drills[0]
        visible[hidden] = 0
        synthetic_drills = len(drills)
    with h5py.File(synthetic / "shard-00001.h5") as h5:
        synthetic_drills += int(np.count_nonzero(h5["instances/class_id"][:] == 15))
    out = tmp_path / "cmp"
    assert inspect_main(["--ycbv", str(data.root), "--list", "keyframe", str(synthetic),
                         "--out", str(out)]) == 0
    table = (out / "ycbv_occlusion.md").read_text()

    def row(name):
        line = next(line for line in table.splitlines() if line.startswith(f"| {name}"))
        return [c.strip() for c in line.strip("|").split("|")]

    drill = row("035_power_drill")
    assert drill[1] == "3"  # the drill is in three keyframes, all with label pixels
    mean = (truth["drill_occlusion"] + truth["tiny_occlusion"]) / 3
    assert float(drill[2]) == pytest.approx(mean, abs=0.01)
    assert drill[4:6] == ["0", "0"]
    assert drill[6:7] == [str(synthetic_drills - 1)] and drill[10] == "1"  # visible_px == 0
    banana = row("011_banana")  # in three keyframes, one without label pixels
    assert banana[1] == "2" and banana[5] == "1" and float(banana[2]) < 0.01
    clamp = row("052_extra_large_clamp")
    assert clamp[1:6] == ["1", "0.000", "0.00", "1", "0"]  # O < 0: clipped to 0
    assert (out / "ycbv_occlusion.png").stat().st_size > 10_000
