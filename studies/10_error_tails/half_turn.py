"""How much of a model's rotation error is one half turn about an object axis: for an object
that is nearly symmetric under that turn (the banana about y), a model that has the rotation
right but the ends swapped scores about 180 degrees.

Per occlusion bin (low O < 0.2, moderate O >= 0.2): the mean and median error as labelled, the
same up to the half turn (the least of the errors to R and to R F, F the turn in the object
frame: the symmetry-aware error of the group {I, F}) and the share of cases nearer R F.

    .venv/bin/python -m studies.10_error_tails.half_turn --checkpoint weights/pn_banana.pt \
        --data data/banana_scan_test --object banana --axis y \
        --registration data/scans/banana/011_banana/registration.json [--json out.json]

``--registration`` scores a built-in's model on scenes of a registered scan, as eval-run does.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eval.binning import PAPER_BINS, in_bin
from eval.metrics import rotation_error_deg
from eval.results import json_fields
from learn.checkpoint import CheckpointError
from learn.data import DataError
from sim.assets.asset import AssetError
from sim.assets.symmetry import ROT_X_180, ROT_Y_180, ROT_Z_180
from sim.dataset.shards import ShardError

from .predictions import predict_test_set

HALF_TURNS = {"x": ROT_X_180, "y": ROT_Y_180, "z": ROT_Z_180}


@dataclass(frozen=True)
class HalfTurnBin:
    """n cases; errors (deg) as labelled and up to the half turn; share nearer the turn."""

    label: str
    n: int
    mean: float
    median: float
    mean_up_to_turn: float
    median_up_to_turn: float
    nearer_turn: float


def half_turn_errors(R_pred: np.ndarray, R_true: np.ndarray, turn: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(B,) errors (deg) of (B, 3, 3) predictions to the labels and to the labels composed
    with ``turn`` (3, 3), an object-frame rotation: to R_true and to R_true @ turn."""
    return rotation_error_deg(R_pred, R_true), rotation_error_deg(R_pred, R_true @ turn)


def half_turn_bins(R_pred: np.ndarray, R_true: np.ndarray, occlusion: np.ndarray,
                   turn: np.ndarray) -> list[HalfTurnBin]:
    """The paper's two occlusion bins of (B, 3, 3) predictions against (B, 3, 3) labels of
    cases with occlusion (B,), ``turn`` (3, 3) the object-frame half turn."""
    plain, turned = half_turn_errors(R_pred, R_true, turn)
    either = np.minimum(plain, turned)
    rows = []
    for label, lo, hi in PAPER_BINS:
        m = in_bin(occlusion, lo, hi)
        rows.append(HalfTurnBin(label, int(m.sum()), *(float(f(v[m])) if m.any() else np.nan
                                                       for v in (plain, either)
                                                       for f in (np.mean, np.median)),
                                float(np.mean(turned[m] < plain[m])) if m.any() else np.nan))
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", required=True, help="a checkpoint or a weights file")
    p.add_argument("--data", required=True, help="a sim-generate test set")
    p.add_argument("--object", required=True)
    p.add_argument("--axis", choices=sorted(HALF_TURNS), default="y",
                   help="the object-frame axis of the half turn")
    p.add_argument("--registration", metavar="JSON",
                   help="registration.json of sim-assets register (as eval-run's)")
    p.add_argument("--json", type=Path, help="also write the rows here")
    args = p.parse_args(argv)
    try:
        if args.json and not args.json.parent.is_dir():
            raise DataError(f"--json {args.json}: its folder does not exist")
        made = predict_test_set(args.checkpoint, args.data, args.object, args.registration)
    except (CheckpointError, DataError, AssetError, ShardError, OSError) as exc:
        print(f"half_turn: {exc}", file=sys.stderr)
        return 2
    rows = half_turn_bins(made.R_pred, made.R_true, made.occlusion, HALF_TURNS[args.axis])
    print(f"{args.checkpoint} on {args.data}: rotation error (deg), as labelled and up to a "
          f"half turn about the object's {args.axis} axis\n")
    print("| O bin | n | mean | median | mean up to the turn | median up to the turn "
          "| nearer the turn |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.label} | {r.n} | {r.mean:.1f} | {r.median:.1f} | {r.mean_up_to_turn:.1f} "
              f"| {r.median_up_to_turn:.1f} | {100 * r.nearer_turn:.0f} % |")
    if args.json:
        args.json.write_text(json.dumps({"checkpoint": args.checkpoint, "data": args.data,
                                         "axis": args.axis,
                                         "bins": [json_fields(r) for r in rows]}, indent=1)
                             + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
