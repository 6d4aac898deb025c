"""How much of models' rotation errors is a turn about one object axis: for an object whose
shape is nearly round about that axis (the pitcher about z), a segment that shows neither
handle nor spout leaves the turn about the axis open, and the error is twist, not swing.

Each error E = R_true^T R_pred (object frame) is split as E = S T, T a turn about the axis (the
twist), S a turn about an axis perpendicular to it (the swing; eval/metrics.py,
``twist_swing_deg``). Per model and paper occlusion bin (low O < 0.2, moderate O >= 0.2): the
mean error, twist and swing, the share of cases over ``--tail`` degrees, and of those the share
whose twist is larger than their swing, the share turned over (swing over 150 degrees, where
the twist is ill-conditioned: at 180 it is arbitrary) and their mean twist and swing.

    .venv/bin/python scripts/axis_twist.py --object pitcher --axis z --data data/pitcher_test \
        --checkpoint weights/pn_pitcher.pt --checkpoint weights/dg_pitcher.pt \
        [--tail 30] [--json out.json] [--plot twist.png]

``--registration`` scores a built-in's models on scenes of a registered scan, as eval-run does.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from eval.binning import PAPER_BINS, in_bin
from eval.evaluate import method_name
from eval.metrics import rotation_error_deg, twist_swing_deg
from eval.predictions import Predictions, predict_test_set
from learn.checkpoint import CheckpointError
from learn.data import DataError
from sim.assets.asset import AssetError

FLIPPED = 150.0  # degrees of swing: the axis turned over
AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


@dataclass(frozen=True)
class TwistBin:
    """One model's cases in one O bin: n; mean error, twist and swing (deg); the share over the
    tail threshold; of those tail cases, the shares with twist > swing and with swing over
    FLIPPED, and their mean twist and swing (deg; NaN without tail cases)."""

    model: str
    label: str
    n: int
    mean_error: float
    mean_twist: float
    mean_swing: float
    over_tail: float
    tail_mostly_twist: float
    tail_flipped: float
    tail_mean_twist: float
    tail_mean_swing: float


def twist_bins(model: str, made: Predictions, axis: np.ndarray, tail: float) -> list[TwistBin]:
    """The paper's two bins of one model's predictions, split about the object-frame ``axis``
    (3,), the tail being the cases whose error exceeds ``tail`` degrees."""
    error = rotation_error_deg(made.R_pred, made.R_true)
    twist, swing = twist_swing_deg(made.R_pred, made.R_true, axis)

    def mean(x: np.ndarray) -> float:
        return float(x.mean()) if len(x) else float("nan")

    rows = []
    for label, lo, hi in PAPER_BINS:
        m = in_bin(made.occlusion, lo, hi)
        t = m & (error > tail)
        rows.append(TwistBin(model, label, int(m.sum()), mean(error[m]), mean(twist[m]),
                             mean(swing[m]), mean((error > tail)[m]),
                             mean((twist > swing)[t]), mean((swing > FLIPPED)[t]),
                             mean(twist[t]), mean(swing[t])))
    return rows


def plot(models: dict[str, Predictions], axis_name: str, axis: np.ndarray, tail: float,
         path: Path) -> None:
    """One panel per model: twist against swing of its moderate cases (O >= 0.2), coloured by
    O, with the tail threshold drawn as the circle twist^2 + swing^2 = tail^2 (its inside: the
    cases with small errors)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(models), figsize=(4.2 * len(models) + 1, 4), squeeze=False,
                             sharey=True, layout="constrained")
    _, lo, hi = PAPER_BINS[1]
    for ax, (name, made) in zip(axes[0], models.items()):
        m = in_bin(made.occlusion, lo, hi)
        twist, swing = twist_swing_deg(made.R_pred[m], made.R_true[m], axis)
        dots = ax.scatter(twist, swing, c=made.occlusion[m], s=6, cmap="viridis", vmin=lo,
                          vmax=hi)
        arc = np.linspace(0, np.pi / 2, 50)
        ax.plot(tail * np.cos(arc), tail * np.sin(arc), color="grey", lw=1)
        ax.set(xlim=(0, 180), ylim=(0, 180), xlabel=f"twist about {axis_name} (deg)",
               title=f"{name}: {m.sum()} cases, O >= {lo}", aspect="equal")
    axes[0][0].set_ylabel("swing (deg)")
    fig.colorbar(dots, ax=axes[0].tolist(), label="occlusion O")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", action="append", required=True,
                   help="a checkpoint or a weights file (repeat for more models)")
    p.add_argument("--data", required=True, help="a sim-generate test set")
    p.add_argument("--object", required=True)
    p.add_argument("--axis", choices=sorted(AXES), default="z",
                   help="the object-frame axis of the twist")
    p.add_argument("--tail", type=float, default=30.0, help="degrees: the tail's threshold")
    p.add_argument("--registration", metavar="JSON",
                   help="registration.json of sim-assets register (as eval-run's)")
    p.add_argument("--json", type=Path, help="also write the rows here")
    p.add_argument("--plot", type=Path, help="also draw twist against swing here (PNG)")
    args = p.parse_args(argv)
    try:
        for flag, out in (("--json", args.json), ("--plot", args.plot)):
            if out and not out.parent.is_dir():
                raise DataError(f"{flag} {out}: its folder does not exist")
        if not 0 < args.tail < 180:
            raise DataError(f"--tail {args.tail}: expected degrees between 0 and 180")
        models, names = {}, set()
        for c in args.checkpoint:  # eval-run's method names: the run folder or the file's stem
            names.add(name := method_name(c, names))
            models[name] = predict_test_set(c, args.data, args.object, args.registration)
    except (CheckpointError, DataError, AssetError, OSError) as exc:
        print(f"axis_twist: {exc}", file=sys.stderr)
        return 2
    axis = AXES[args.axis]
    rows = [r for name, made in models.items() for r in twist_bins(name, made, axis, args.tail)]
    print(f"{args.data}: rotation errors (deg) split into the twist about the object's "
          f"{args.axis} axis and the swing; tail: errors over {args.tail:g} degrees\n")
    print("| model | O bin | n | mean error | mean twist | mean swing | over the tail "
          f"| tail: twist > swing | tail: swing > {FLIPPED:g} | tail: mean twist / swing |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.model} | {r.label} | {r.n} | {r.mean_error:.1f} | {r.mean_twist:.1f} "
              f"| {r.mean_swing:.1f} | {100 * r.over_tail:.1f} % "
              f"| {100 * r.tail_mostly_twist:.0f} % | {100 * r.tail_flipped:.0f} % "
              f"| {r.tail_mean_twist:.1f} / {r.tail_mean_swing:.1f} |")
    if args.json:
        args.json.write_text(json.dumps({"data": args.data, "axis": args.axis, "tail": args.tail,
                                         "bins": [asdict(r) for r in rows]}, indent=1) + "\n")
    if args.plot:
        plot(models, args.axis, axis, args.tail, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
