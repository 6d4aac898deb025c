"""Pose estimates in the BOP challenge's results format, both ways: one CSV per method, as
the BOP toolkit's ``inout.save_bop_results`` writes it and ``inout.load_bop_results`` reads it
(thodan/bop_toolkit, ``bop_toolkit_lib/inout.py``)::

    scene_id,im_id,obj_id,score,R,t,time
    48,1,15,1.0,0.12 -0.98 ... (9 numbers, row-major),512.3 -31.0 901.2 (millimetres),0.031

``time`` is the method's time for the whole image in seconds (the same on every row of an
image), -1 when unknown. The lines are joined by newlines with none after the last, the
header first, as the toolkit writes them; reading accepts the header or none, a final
newline, blank lines and CRLF line ends.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HEADER = "scene_id,im_id,obj_id,score,R,t,time"
FIELDS = HEADER.split(",")


class BOPResultsError(ValueError):
    """A results CSV that cannot be read: names the file, the line and the field."""


@dataclass(frozen=True)
class BOPEstimate:
    """One pose estimate of one object in one image: R (3, 3) object to camera, t (3,) in
    metres (millimetres in the file), score (higher is more confident), time (seconds for
    the image, -1 unknown)."""

    scene_id: int
    im_id: int
    obj_id: int
    score: float
    R: np.ndarray
    t: np.ndarray
    time: float = -1.0

    @property
    def image(self) -> tuple[int, int]:
        return self.scene_id, self.im_id


def _numbers(values) -> str:
    return " ".join(str(float(v)) for v in np.asarray(values, float).ravel())


def write_bop_results(path: str | Path, estimates: list[BOPEstimate]) -> None:
    """Write ``estimates`` to ``path`` (its folder made), one line each after the header."""
    lines = [HEADER] + [
        f"{e.scene_id},{e.im_id},{e.obj_id},{float(e.score)},{_numbers(e.R)},"
        f"{_numbers(np.asarray(e.t, float) * 1000.0)},{float(e.time)}" for e in estimates]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join(lines))


def _field(path: Path, line: int, name: str, text: str, count: int | None = None):
    """An int (ids), a float or ``count`` floats, parsed from one field; BOPResultsError
    naming it otherwise."""
    expected = ("an integer" if name in FIELDS[:3] else
                f"{count} numbers separated by spaces" if count else "a number")
    try:
        if name in FIELDS[:3]:
            value = int(text)
            if value < 0:
                raise ValueError
            return value
        if count is None:
            value = float(text)
            if math.isnan(value):
                raise ValueError
            return value
        values = np.array([float(v) for v in text.split()], float)
        if len(values) != count or not np.all(np.isfinite(values)):
            raise ValueError
        return values
    except ValueError:
        raise BOPResultsError(f"{path}, line {line}, field {name}: expected {expected}, got "
                              f"{text.strip()!r}") from None


def read_bop_results(path: str | Path) -> list[BOPEstimate]:
    """Every estimate of a results CSV, in file order (translations in metres). Raises
    BOPResultsError for a file that is missing or unreadable, or a line that has not 7
    comma-separated fields or whose field does not parse (the first such line and field)."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise BOPResultsError(f"--results {path}: cannot read it "
                              f"({getattr(exc, 'strerror', None) or exc})") from None
    estimates = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or (number == 1 and line.strip() == HEADER):
            continue
        parts = line.split(",")
        if len(parts) != len(FIELDS):
            raise BOPResultsError(f"{path}, line {number}: expected the {len(FIELDS)} "
                                  f"comma-separated fields {HEADER}, got {len(parts)}")
        v = {name: _field(path, number, name, text, 9 if name == "R" else
                          3 if name == "t" else None)
             for name, text in zip(FIELDS, parts)}
        R = v["R"].reshape(3, 3)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-3) or np.linalg.det(R) < 0:
            raise BOPResultsError(f"{path}, line {number}, field R: expected a rotation "
                                  "matrix (orthonormal, determinant +1, row-major)")
        estimates.append(BOPEstimate(v["scene_id"], v["im_id"], v["obj_id"], v["score"], R,
                                     v["t"] / 1000.0, v["time"]))
    return estimates


def method_of(path: str | Path) -> str:
    """The method a results file is named after: BOP's ``METHOD_DATASET-SPLIT.csv`` gives
    METHOD, any other name its stem."""
    stem = Path(path).stem
    match = re.fullmatch(r"([^_]+)_[^_]+-[^_]+", stem)
    return match.group(1) if match else stem
