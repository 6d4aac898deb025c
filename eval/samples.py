"""eval-run's samples.csv: one row per (method, case), a Score of eval/results.py less its
predicted pose. ``write_samples`` writes it (eval/report.py); ``read_samples`` reads it back for
what compares errors case by case (scripts/paired_compare.py, and the studies of studies/).

Columns, in order: SAMPLES_FIELDS. Errors are in degrees (rotations) and metres (ADD, ADD-S,
translation), ``inf`` for a miss (``output`` False).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from eval.results import ERROR_KEYS, Score

SAMPLES_FIELDS = ("method", "frame_id", "group", "occluder", "object", "occlusion", "output",
                  *ERROR_KEYS)
_TEXT = ("method", "frame_id", "group", "occluder", "object")
_BOOLS = {"True": True, "False": False}


class SamplesError(ValueError):
    """A samples.csv that cannot be read: names the file and what was expected."""


def write_samples(path: Path, scores: Sequence[Score]) -> None:
    """Write ``scores`` to ``path``, a row each, without their predicted poses."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, SAMPLES_FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(asdict(s) for s in scores)


def read_samples(path: Path, method: str | None = None) -> list[Score]:
    """The rows of ``method`` in ``path`` (default: the method of the file's first row), in
    file order, as Scores whose ``R_pred`` and ``t_pred`` are None. Raises SamplesError for a
    file that is missing or not a UTF-8 CSV, lacks a column of SAMPLES_FIELDS, holds a value
    that does not parse (its line named) or holds no row of ``method``."""
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [f for f in SAMPLES_FIELDS if f not in (reader.fieldnames or [])]
            if missing:
                raise SamplesError(f"{path}: expected eval-run's samples.csv; missing "
                                   f"columns: {', '.join(missing)}")
            rows = [(reader.line_num, row) for row in reader]
    except OSError as exc:
        raise SamplesError(f"{path}: cannot read it ({exc.strerror or exc})") from exc
    except (UnicodeDecodeError, csv.Error) as exc:
        raise SamplesError(f"{path}: expected eval-run's samples.csv, a UTF-8 CSV ({exc})"
                           ) from exc
    if not rows:
        raise SamplesError(f"{path}: holds no rows")
    method = method if method is not None else rows[0][1]["method"]
    scores = []
    for line, row in rows:
        if row["method"] != method:
            continue
        try:
            scores.append(Score(**{f: row[f] for f in _TEXT},
                                occlusion=float(row["occlusion"]), output=_BOOLS[row["output"]],
                                **{k: float(row[k]) for k in ERROR_KEYS}))
        except (KeyError, ValueError, TypeError) as exc:
            raise SamplesError(f"{path}, line {line}: expected numbers for occlusion and the "
                               f"errors, and True or False for output ({exc!r})") from exc
    if not scores:
        raise SamplesError(f"{path}: no rows of method {method!r}")
    return scores
