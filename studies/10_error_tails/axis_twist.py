"""How much of models' rotation errors is a turn about one object axis: for an object whose
shape is nearly round about that axis (the pitcher about z), a segment that shows neither
handle nor spout leaves the turn about the axis open, and the error is twist with the axis
kept; a model that gets the axis itself wrong errs by swing.

Each error E = R_true^T R_pred (object frame) is split as E = S T, T a turn about the axis (the
twist), S a turn about an axis perpendicular to it (the swing; eval/metrics.py,
``twist_swing_deg``). Per model and paper occlusion bin (low O < 0.2, moderate O >= 0.2): the
cases with a pose and the misses, the mean error, twist and swing, the share over ``--tail``
degrees, and of those tail cases three kinds: the axis kept (swing under AXIS_KEPT degrees,
a turn about the axis), the axis turned over (swing over TURNED_OVER, where the twist is
ill-conditioned: at 180 it is arbitrary), and the rest; and the mean twist and swing of the
tail cases not turned over.

    .venv/bin/python -m studies.10_error_tails.axis_twist \
        --object pitcher --axis z --data data/pitcher_test \
        --checkpoint weights/pn_pitcher.pt --checkpoint weights/dg_pitcher.pt \
        [--tail 30] [--seed 0] [--json out.json] [--plot twist.png]

``--registration`` scores a built-in's models on scenes of a registered scan, as eval-run
does; ``--seed`` draws other point samples of the same segments (eval-run's is 0).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eval.binning import PAPER_BINS, in_bin
from eval.evaluate import method_name
from eval.metrics import rotation_error_deg
from eval.results import json_fields
from learn.checkpoint import CheckpointError
from learn.data import DataError
from sim.assets.asset import AssetError
from sim.dataset.shards import ShardError

from .predictions import Predictions, predict_test_set
from .twist_swing import twist_swing_deg

AXIS_KEPT = 15.0  # degrees of swing: under it, the error is a turn about the axis
TURNED_OVER = 150.0  # degrees of swing: over it, the axis is turned over
AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


@dataclass(frozen=True)
class TwistBin:
    """One model's cases in one O bin: n with a pose, misses; mean error, twist and swing
    (deg); the share of the n over the tail threshold; of those tail cases, the shares with
    the axis kept and turned over, and the mean twist and swing (deg) of those not turned over
    (NaN where a share or mean has no case)."""

    model: str
    label: str
    n: int
    misses: int
    mean_error: float
    mean_twist: float
    mean_swing: float
    over_tail: float
    tail_axis_kept: float
    tail_turned_over: float
    tail_mean_twist: float
    tail_mean_swing: float


def twist_bins(model: str, made: Predictions, axis: np.ndarray, tail: float) -> list[TwistBin]:
    """The paper's two bins of one model's predictions, split about the object-frame ``axis``
    (3,), the tail being the cases whose error exceeds ``tail`` degrees."""
    error = rotation_error_deg(made.R_pred, made.R_true)
    twist, swing = twist_swing_deg(made.R_pred, made.R_true, axis)

    def mean(x: np.ndarray) -> float:
        return float(x.mean()) if len(x) else math.nan

    rows = []
    for label, lo, hi in PAPER_BINS:
        m = in_bin(made.occlusion, lo, hi)
        t = m & (error > tail)
        kept = t & (swing <= TURNED_OVER)
        rows.append(TwistBin(model, label, int(m.sum()),
                             int(in_bin(made.missed_occlusion, lo, hi).sum()),
                             mean(error[m]), mean(twist[m]), mean(swing[m]),
                             mean((error > tail)[m]), mean((swing < AXIS_KEPT)[t]),
                             mean((swing > TURNED_OVER)[t]), mean(twist[kept]),
                             mean(swing[kept])))
    return rows


def plot(models: dict[str, Predictions], axis_name: str, axis: np.ndarray, tail: float,
         path: Path) -> None:
    """One panel per model: twist against swing of its moderate cases (O >= 0.2), coloured by
    O; the tail's edge (an error of ``tail`` degrees: cos(tail/2) = cos(twist/2) cos(swing/2))
    and the lines of AXIS_KEPT and TURNED_OVER drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(models), figsize=(4.2 * len(models) + 1, 4), squeeze=False,
                             sharey=True, layout="constrained")
    _, lo, hi = PAPER_BINS[1]
    edge_twist = np.linspace(0, tail, 60)
    edge_swing = np.degrees(2 * np.arccos(np.clip(np.cos(np.radians(tail) / 2)
                                                  / np.cos(np.radians(edge_twist) / 2), -1, 1)))
    for ax, (name, made) in zip(axes[0], models.items()):
        m = in_bin(made.occlusion, lo, hi)
        twist, swing = twist_swing_deg(made.R_pred[m], made.R_true[m], axis)
        dots = ax.scatter(twist, swing, c=made.occlusion[m], s=6, cmap="viridis", vmin=lo,
                          vmax=hi)
        ax.plot(edge_twist, edge_swing, color="grey", lw=1)
        for level in (AXIS_KEPT, TURNED_OVER):
            ax.axhline(level, color="grey", lw=0.6, ls="--")
        ax.set(xlim=(0, 180), ylim=(0, 180), xlabel=f"twist about {axis_name} (deg)",
               title=f"{name}: {m.sum()} cases, O >= {lo}", aspect="equal")
    axes[0][0].set_ylabel("swing (deg)")
    fig.colorbar(dots, ax=axes[0].tolist(), label="occlusion O")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def check_outputs(json_path: Path | None, plot_path: Path | None) -> None:
    """DataError naming the first flag whose file cannot be written where it asks."""
    for flag, out in (("--json", json_path), ("--plot", plot_path)):
        if out and (not out.parent.is_dir() or out.is_dir()):
            raise DataError(f"{flag} {out}: expected a file in an existing folder")
    if plot_path and plot_path.suffix.lower() != ".png":
        raise DataError(f"--plot {plot_path}: expected a .png file")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", action="append", required=True,
                   help="a checkpoint or a weights file (repeat for more models)")
    p.add_argument("--data", required=True, help="a sim-generate test set")
    p.add_argument("--object", required=True)
    p.add_argument("--axis", choices=sorted(AXES), default="z",
                   help="the object-frame axis of the twist")
    p.add_argument("--tail", type=float, default=30.0, help="degrees: the tail's threshold")
    p.add_argument("--seed", type=int, default=0, help="the point samples' seed (eval-run's 0)")
    p.add_argument("--registration", metavar="JSON",
                   help="registration.json of sim-assets register (as eval-run's)")
    p.add_argument("--json", type=Path, help="also write the rows here")
    p.add_argument("--plot", type=Path, help="also draw twist against swing here (PNG)")
    args = p.parse_args(argv)
    axis = AXES[args.axis]
    try:
        check_outputs(args.json, args.plot)
        if not 0 < args.tail < 180:
            raise DataError(f"--tail {args.tail}: expected degrees between 0 and 180")
        models, names = {}, set()
        for c in args.checkpoint:  # eval-run's method names: the run folder or the file's stem
            names.add(name := method_name(c, names))
            models[name] = predict_test_set(c, args.data, args.object, args.registration,
                                            args.seed)
        rows = [r for name, made in models.items()
                for r in twist_bins(name, made, axis, args.tail)]
        if args.json:
            args.json.write_text(json.dumps(
                {"data": args.data, "axis": args.axis, "tail": args.tail, "seed": args.seed,
                 "bins": [json_fields(r) for r in rows]}, indent=1) + "\n")
        if args.plot:
            plot(models, args.axis, axis, args.tail, args.plot)
    except (CheckpointError, DataError, AssetError, ShardError, OSError) as exc:
        print(f"axis_twist: {exc}", file=sys.stderr)
        return 2
    print(f"{args.data}: rotation errors (deg) split into the twist about the object's "
          f"{args.axis} axis and the swing; tail: errors over {args.tail:g} degrees\n")
    print(f"| model | O bin | n | misses | mean error | mean twist | mean swing | over the tail "
          f"| tail: axis kept (swing < {AXIS_KEPT:g}) | tail: turned over (swing > "
          f"{TURNED_OVER:g}) | tail not turned over: mean twist / swing |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.model} | {r.label} | {r.n} | {r.misses} | {r.mean_error:.1f} "
              f"| {r.mean_twist:.1f} | {r.mean_swing:.1f} | {100 * r.over_tail:.1f} % "
              f"| {100 * r.tail_axis_kept:.0f} % | {100 * r.tail_turned_over:.0f} % "
              f"| {r.tail_mean_twist:.1f} / {r.tail_mean_swing:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
