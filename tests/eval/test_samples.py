"""samples.csv (eval/samples.py): written and read back, checked with Python's csv module, and
each kind of bad file refused with its name."""

import csv
import math
from dataclasses import replace

import pytest

from eval.results import Score
from eval.samples import SAMPLES_FIELDS, SamplesError, read_samples, write_samples


def scores() -> list[Score]:
    """Two pn cases (one a miss, with no group nor occluder) and one dg case; the predicted
    pose is not written."""
    common = dict(object="035_power_drill", occluder="resting")
    return [Score("pn", "shard-00000.h5:0", "O=0.20", occlusion=0.25, output=True,
                  rot_err_deg=3.5, rot_err_sym_deg=3.5, add_m=0.012, adds_m=0.004,
                  t_err_m=0.0, R_pred=[[1, 0, 0], [0, 1, 0], [0, 0, 1]], t_pred=[0, 0, 1],
                  **common),
            Score("pn", "shard-00000.h5:1", "", "", "035_power_drill", occlusion=-0.01,
                  output=False),
            Score("dg", "shard-00000.h5:0", "O=0.20", occlusion=0.25, output=True,
                  rot_err_deg=170.0, rot_err_sym_deg=10.0, add_m=0.2, adds_m=0.01,
                  t_err_m=0.0, **common)]


def test_round_trip_by_method(tmp_path):
    path = tmp_path / "samples.csv"
    write_samples(path, scores())
    without_pose = [replace(s, R_pred=None, t_pred=None) for s in scores()]
    assert read_samples(path) == without_pose[:2]  # the first row's method by default
    assert read_samples(path, "dg") == without_pose[2:]
    miss = read_samples(path)[1]
    assert miss.output is False and math.isinf(miss.rot_err_deg) and miss.occlusion == -0.01
    assert (miss.group, miss.occluder) == ("", "")


def test_the_file_is_plain_csv_in_the_documented_columns(tmp_path):
    path = tmp_path / "samples.csv"
    write_samples(path, scores())
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == SAMPLES_FIELDS
    assert (rows[0]["rot_err_deg"], rows[0]["output"], rows[1]["add_m"]) == ("3.5", "True", "inf")


HEADER = ",".join(SAMPLES_FIELDS) + "\n"
GOOD = "pn,f0,,,drill,0.1,True,1,1,1,1,1\n"


@pytest.mark.parametrize("data, message", [
    (b"method,occlusion,rot_err_deg\npn,0.1,2.0\n", "missing columns: frame_id, group"),
    ((HEADER + "pn,f0,,,drill,0.1,yes,1,1,1,1,1\n").encode(), "line 2"),
    # a blank line is skipped, and the bad row's own line is named
    ((HEADER + GOOD + "\n" + "pn,f1,,,drill,zero,True,1,1,1,1,1\n").encode(), "line 4"),
    (HEADER.encode(), "holds no rows"),
    (b"\x89PNG\r\n\x1a\n\xff\xfe\x00", "a UTF-8 CSV"),
])
def test_bad_files_are_refused_by_name(tmp_path, data, message):
    path = tmp_path / "samples.csv"
    path.write_bytes(data)
    with pytest.raises(SamplesError, match=message) as info:
        read_samples(path)
    assert str(path) in str(info.value)


def test_a_method_absent_and_a_missing_file(tmp_path):
    path = tmp_path / "samples.csv"
    write_samples(path, scores())
    with pytest.raises(SamplesError, match="no rows of method 'yolo'"):
        read_samples(path, "yolo")
    with pytest.raises(SamplesError, match="cannot read it") as info:
        read_samples(tmp_path / "absent.csv")
    assert str(tmp_path / "absent.csv") in str(info.value)
