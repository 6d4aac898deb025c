"""The scene file's writer and reader: exact numbers, stable bytes, one-line errors."""

from __future__ import annotations

import gzip
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.core.errors import ConfigError
from sim.dataset.scene_file import (
    PlacedRecord,
    SceneRecord,
    ViewRecord,
    decode_lines,
    encode_lines,
    noise_from_list,
    noise_to_list,
    pose_from_list,
    pose_to_list,
    read_scene_file,
    write_scene_file,
)


def random_pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


def record(rng: np.random.Generator) -> SceneRecord:
    noise = noise_to_list(np.random.default_rng(7).bit_generator.state)
    views = (ViewRecord(0, "ycbv1", random_pose(rng)),
             ViewRecord(1, "ycbv2", random_pose(rng), PlacedRecord("x", random_pose(rng),
                                                                   "resting"),
                        0.4, 9, (3.1, 1.2, 1.0, 1.0, 0.9, 0.01, -0.2, 0.3), noise))
    return SceneRecord(2, "bin", rng.uniform(size=(5, 6)), (0.3, 0.4, 0.5), ("a", "b"),
                       np.stack([random_pose(rng), random_pose(rng)]), np.array([True, False]),
                       1, 160, views)


def test_poses_round_trip_bit_for_bit():
    rng = np.random.default_rng(0)
    for _ in range(20):
        T = random_pose(rng)
        assert np.array_equal(pose_from_list(pose_to_list(T)), T)


def test_records_round_trip_through_their_lines():
    original = record(np.random.default_rng(1))
    (back,) = decode_lines(encode_lines([original]))
    assert np.array_equal(back.poses, original.poses)
    assert np.array_equal(back.support, original.support)
    assert back.names == original.names and back.views[1].occluder.name == "x"
    assert np.array_equal(back.views[1].occluder.pose, original.views[1].occluder.pose)
    assert back.views[1].lights == original.views[1].lights
    assert back.views[0].level is None and back.views[1].level == 0.4
    assert back.object_names == {"a", "b", "x"}


def test_a_noise_state_restores_the_same_draws():
    rng = np.random.default_rng(3)
    rng.normal(size=5)  # a state part way along
    state = noise_to_list(rng.bit_generator.state)
    expected = rng.normal(size=4)
    again = np.random.default_rng(0)
    again.bit_generator.state = noise_from_list(list(state))
    assert np.array_equal(again.normal(size=4), expected)


def test_equal_content_gives_equal_bytes(tmp_path):
    lines = encode_lines([record(np.random.default_rng(2))])
    header = {"config": {}, "frames": 2, "frames_per_shard": 1, "cameras": {"ycbv1": [],
              "ycbv2": []}, "models": {"a": "0", "b": "0", "x": "0"}}
    a = write_scene_file(tmp_path / "a.jsonl.gz", header, lines).read_bytes()
    b = write_scene_file(tmp_path / "b.jsonl.gz", header, lines).read_bytes()
    assert a == b
    with pytest.raises(ConfigError, match="view 0 has shard 2, expected 0"):
        read_scene_file(tmp_path / "a.jsonl.gz")  # the record is of shard 2


HEADER = (b'{"schema": "rotsim.scenes/1", "config": {}, "frames": 1, "frames_per_shard": 1, '
          b'"cameras": {}, "models": {}}\n')


def test_records_a_replay_could_not_render_are_named(tmp_path):
    rng = np.random.default_rng(4)
    header = {"config": {}, "frames": 2, "frames_per_shard": 2, "cameras": {"ycbv1": []},
              "models": {"a": "0", "b": "0", "x": "0"}}
    good = record(rng)
    views = (good.views[0], ViewRecord(1, "ycbv1", good.views[1].T_world_cam))
    path = write_scene_file(tmp_path / "s.jsonl.gz", header,
                            encode_lines([replace(good, shard=0, views=views)]))
    assert len(read_scene_file(path).scenes) == 1
    for bad, message in ((replace(good, shard=0), "view 1 has camera 'ycbv2', not one of"),
                         (replace(good, shard=1, views=views), "view 0 has shard 1, expected 0"),
                         (replace(good, shard=0, views=views[::-1]),
                          "view 0 has frame 1, expected 0")):
        write_scene_file(path, header, encode_lines([bad]))
        with pytest.raises(ConfigError, match=message):
            read_scene_file(path)
    write_scene_file(path, {**header, "frames": 3}, encode_lines([replace(good, shard=0,
                                                                          views=views)]))
    with pytest.raises(ConfigError, match="2 views, its header says 3 frames"):
        read_scene_file(path)


@pytest.mark.parametrize("content", [b"not gzip", gzip.compress(b'{"schema": "other"}\n', mtime=0),
                                     gzip.compress(HEADER + b'{"x": 1}\n', mtime=0),
                                     gzip.compress(b'{"schema": "rotsim.scenes/1"}\n', mtime=0),
                                     gzip.compress(b"", mtime=0)],
                         ids=["not gzip", "other schema", "bad record", "no header keys", "empty"])
def test_a_bad_file_is_one_error_naming_the_flag(tmp_path, content):
    path = tmp_path / "bad.jsonl.gz"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=r"^--scenes .*bad.jsonl.gz: "):
        read_scene_file(path)
