"""Published expectations: per-frame pose digests and target O, and the first difference."""

from __future__ import annotations

import hashlib

import h5py
import numpy as np

from sim.bench.expected import (
    FrameExpectation,
    first_difference,
    frame_expectations,
    read_expected,
    write_expected,
)


def test_expectations_are_the_frames_poses_and_target_o(reference):
    expected = frame_expectations(reference)
    with h5py.File(reference / "shard-00000.h5", "r") as h5:
        t = {k: h5["instances"][k][()] for k in ("frame", "instance_id", "class_id", "pose",
                                                  "occlusion", "is_target")}
    rows = t["frame"] == 1
    blob = (t["instance_id"][rows].astype(np.int32).tobytes()
            + t["class_id"][rows].astype(np.int32).tobytes()
            + t["pose"][rows].astype(np.float32).tobytes())
    assert expected[1].poses == hashlib.sha256(blob).hexdigest()[:16]
    assert expected[1].occlusion == tuple(t["occlusion"][rows & t["is_target"]].tolist())
    frames = 0
    for path in sorted(reference.glob("shard-*.h5")):
        with h5py.File(path, "r") as h5:
            frames += len(h5["K"])
    assert len(expected) == frames


def test_the_first_difference_is_named_by_part_and_frame():
    published = [FrameExpectation("a" * 16, (0.30,)), FrameExpectation("b" * 16, (0.5, 0.1))]
    near = [published[0], FrameExpectation("b" * 16, (0.504, 0.1))]
    assert first_difference("drill/O_0.30", published, near) is None
    far = [published[0], FrameExpectation("b" * 16, (0.5, 0.106))]
    diff = first_difference("drill/O_0.30", published, far)
    assert (diff.part, diff.frame) == ("drill/O_0.30", 1) and "target O 0.1060" in str(diff)
    moved = [FrameExpectation("c" * 16, (0.30,)), published[1]]
    assert "poses differ" in str(first_difference("p", published, moved))
    assert "1 frames rendered, 2 published" in str(first_difference("p", published,
                                                                    published[:1]))


def test_expectations_round_trip_through_their_file(tmp_path):
    parts = {"x/a": [FrameExpectation("d" * 16, (0.1234567,))]}
    path = write_expected(tmp_path / "expected.json", "tiny", "f" * 16, parts)
    digest, back = read_expected(path)
    assert digest == "f" * 16 and back["x/a"][0].poses == "d" * 16
    assert abs(back["x/a"][0].occlusion[0] - 0.1234567) < 1e-6
