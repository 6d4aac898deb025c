"""Learning curves of learn-train runs: validation error and training loss against the
training samples seen. A RUN is a learn-train --out folder (its metrics.csv) or a checkpoint
or weights file (the history it records: weights/*.pt keep their run's curve).

    .venv/bin/python scripts/plot_run.py RUN [RUN ...] --out docs/img/run80k_pn_curve.png
    .venv/bin/python scripts/plot_run.py weights/pn_pitcher.pt weights/dg_pitcher.pt --out c.png

Also prints each run's epochs as a Markdown table (samples seen, train loss, val error,
samples/s, minutes so far).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from eval.curves import plot_learning_curves


def read_history(run: Path) -> list[dict]:
    """A run's epochs as dicts of floats (one per epoch): the rows of ``run/metrics.csv``, or
    the history a checkpoint or weights file ``run`` records."""
    if run.is_file():
        return file_history(run)
    path = run / "metrics.csv"
    try:
        rows = list(csv.DictReader(path.open()))
    except OSError as exc:
        raise ValueError(f"{path}: expected a learn-train run's metrics.csv "
                         f"({exc.strerror})") from None
    if not rows:
        raise ValueError(f"{path}: no epoch recorded yet")
    return [{k: float(v) for k, v in row.items()} for row in rows]


def file_history(path: Path) -> list[dict]:
    """The per-epoch history a learn-train checkpoint or a weights file records; ValueError
    (learn's CheckpointError) naming the file when it is not one."""
    from learn.checkpoint import read_torch_file

    history = read_torch_file(path, flag="RUN").get("history")
    if not history:
        raise ValueError(f"RUN {path}: records no epoch (not a learn-train checkpoint or "
                         "weights file)")
    return [{k: float(v) for k, v in epoch.items()} for epoch in history]


def table(name: str, history: list[dict]) -> str:
    """A run's epochs as a Markdown table; with a column of the symmetry-aware validation
    error where it differs from the plain one (an object with a declared symmetry)."""
    sym = any(h.get("val_sym_error_deg", h["val_error_deg"]) != h["val_error_deg"]
              for h in history)
    head = "| epoch | samples seen | train loss (deg) | val error (deg) | "
    head += "symmetry-aware val error (deg) | " if sym else ""
    lines = [f"{name}:", "", head + "samples/s | minutes |", "|---" * (7 if sym else 6) + "|"]
    seen = minutes = 0.0
    for h in history:
        seen += h["samples"]
        minutes += h["seconds"] / 60
        val = f"{h['val_error_deg']:.1f} | " + (f"{h['val_sym_error_deg']:.1f} | " if sym else "")
        lines.append(f"| {h['epoch']:.0f} | {seen:,.0f} | {h['train_loss_deg']:.1f} | {val}"
                     f"{h['samples_per_s']:.0f} | {minutes:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                   help="learn-train --out folder, or a checkpoint or weights file")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = p.parse_args(argv)
    try:
        runs = [(run.stem if run.is_file() else run.name, read_history(run))
                for run in args.runs]
    except ValueError as exc:
        print(f"plot_run: {exc}", file=sys.stderr)
        return 2
    plot_learning_curves(runs, args.out)
    print("\n\n".join(table(name, history) for name, history in runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
