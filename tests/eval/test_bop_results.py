"""BOP results files both ways: what the toolkit's save_bop_results writes, a file of another
program read back, and a one-line error naming the file, line and field of a bad row."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.bop_results import (
    HEADER,
    BOPEstimate,
    BOPResultsError,
    method_of,
    read_bop_results,
    write_bop_results,
)


def estimates(n: int = 3) -> list[BOPEstimate]:
    R = Rotation.random(n, random_state=1).as_matrix()
    return [BOPEstimate(48, i + 1, 15, 0.5 + i, R[i], np.array([0.01 * i, -0.02, 0.9]), 0.25)
            for i in range(n)]


def test_the_toolkits_layout_and_a_round_trip(tmp_path):
    path = tmp_path / "out" / "mine_ycbv-test.csv"
    write_bop_results(path, estimates())
    text = path.read_text()
    lines = text.split("\n")
    assert lines[0] == HEADER and len(lines) == 4 and not text.endswith("\n")
    scene, im, obj, score, R, t, time = lines[1].split(",")
    assert (scene, im, obj, score, time) == ("48", "1", "15", "0.5", "0.25")
    assert len(R.split()) == 9 and np.allclose([float(v) for v in t.split()], [0, -20, 900])
    back = read_bop_results(path)
    for a, b in zip(back, estimates()):
        assert (a.scene_id, a.im_id, a.obj_id, a.score, a.time) == (
            b.scene_id, b.im_id, b.obj_id, b.score, b.time)
        assert np.array_equal(a.R, b.R) and np.allclose(a.t, b.t, atol=1e-15)


def test_a_file_of_another_program(tmp_path):
    """No header, CRLF line ends, a blank line and a final newline, integers for numbers."""
    path = tmp_path / "other.csv"
    path.write_text("1,2,3,1,1 0 0 0 1 0 0 0 1,10 20 30,-1\r\n\r\n1,3,3,0.2,0 -1 0 1 0 0 0 0 1,"
                    "0 0 500,-1\r\n")
    first, second = read_bop_results(path)
    assert first.image == (1, 2) and np.allclose(first.t, [0.01, 0.02, 0.03])
    assert second.score == 0.2 and np.allclose(second.R @ [1, 0, 0], [0, 1, 0])


@pytest.mark.parametrize("row, where", [
    ("48,1,15,1", "line 2: expected the 7 comma-separated fields"),
    ("48,x,15,1,1 0 0 0 1 0 0 0 1,0 0 0,-1", "line 2, field im_id: expected an integer"),
    ("48,1,15,high,1 0 0 0 1 0 0 0 1,0 0 0,-1", "line 2, field score: expected a number"),
    ("48,1,15,nan,1 0 0 0 1 0 0 0 1,0 0 0,-1", "line 2, field score"),
    ("48,1,15,1,1 0 0 0 1 0 0 0,0 0 0,-1", "line 2, field R: expected 9 numbers"),
    ("48,1,15,1,2 0 0 0 1 0 0 0 1,0 0 0,-1", "line 2, field R: expected a rotation"),
    ("48,1,15,1,1 0 0 0 1 0 0 0 1,0 0,-1", "line 2, field t: expected 3 numbers"),
    ("48,1,15,1,1 0 0 0 1 0 0 0 1,0 0 inf,-1", "line 2, field t"),
    ("48,1,15,1,1 0 0 0 1 0 0 0 1,0 0 0,soon", "line 2, field time"),
])
def test_a_malformed_row_is_named_by_line_and_field(tmp_path, row, where):
    path = tmp_path / "bad.csv"
    path.write_text(f"{HEADER}\n{row}\n")
    with pytest.raises(BOPResultsError) as err:
        read_bop_results(path)
    message = str(err.value)
    assert message.startswith(f"{path}, {where}") and "\n" not in message


def test_a_missing_file(tmp_path):
    with pytest.raises(BOPResultsError, match="cannot read it"):
        read_bop_results(tmp_path / "none.csv")


def test_the_method_is_named_after_the_file():
    assert method_of("results/cosypose_ycbv-test.csv") == "cosypose"
    assert method_of("my results.csv") == "my results"
