"""Several runs against one reference on the same test cases, as a screen of variants reads
(scripts/table1_studies.sh's DG screen): per run its means in the low and moderate bins and
over 0.2 <= O < 0.5, and its mean paired difference from the reference in each of them, with
the 95 % bootstrap interval and the share of cases it is better on (eval/paired.py, as
scripts/paired_compare.py gives for one pair). Prints a Markdown table; ``--json`` writes the
rows, ``--plot`` draws the differences with their intervals, one panel per bin.

    .venv/bin/python scripts/screen_table.py WORK/reports/screen5/dg_drill/samples.csv \
        WORK/reports/screen5/dg_drill_*/samples.csv WORK/reports/screen5/pn_drill/samples.csv \
        [--json screen.json] [--plot screen.png]

Each file is eval-run's samples.csv, its run named by its folder; each file's first method
is read. Every file must hold the reference's cases.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from paired_compare import InputError, read_errors

from eval.binning import PAPER_BINS
from eval.paired import PairedDifference, paired_bins

#: The bins a variant is read on: the paper's two, and the moderate part its figure speaks for.
SCREEN_BINS = [*PAPER_BINS, ("0.2-0.5", 0.2, 0.5)]


@dataclass(frozen=True)
class ScreenRow:
    """One run: its name (its samples.csv's folder), method, and per bin of SCREEN_BINS its
    paired statistics against the reference (mean_a: the reference's, mean_b: the run's)."""

    run: str
    method: str
    bins: list[PairedDifference]


def screen(reference: Path, runs: list[Path]) -> tuple[str, list[ScreenRow]]:
    """(the reference's run name, a row per run) over the reference's cases."""
    _, ref = read_errors(reference, None, "REFERENCE")
    ids = sorted(ref)
    occlusion = np.array([ref[i][0] for i in ids])
    err_ref = np.array([ref[i][1] for i in ids])
    rows = []
    for path in runs:
        method, cases = read_errors(path, None, "RUN")
        if cases.keys() != ref.keys():
            raise InputError(f"{path} and {reference}: not the same cases "
                             f"({len(cases.keys() ^ ref.keys())} cases in one only)")
        err = np.array([cases[i][1] for i in ids])
        rows.append(ScreenRow(path.parent.name, method,
                              paired_bins(err_ref, err, occlusion, SCREEN_BINS)))
    return reference.parent.name, rows


def markdown(reference: str, rows: list[ScreenRow]) -> str:
    labels = [label for label, _, _ in SCREEN_BINS]
    head = ("| run | " + " | ".join(f"{b} mean" for b in labels) + " | "
            + " | ".join(f"{b}: run - {reference} (95 % CI), better on" for b in labels) + " |")
    lines = [head, "|---" * (1 + 2 * len(labels)) + "|"]
    for row in rows:
        means = " | ".join(f"{b.mean_b:.2f}" for b in row.bins)
        diffs = " | ".join(f"{b.diff:+.2f} [{b.ci_lo:+.2f}, {b.ci_hi:+.2f}], "
                           f"{100 * b.b_better:.0f} %" for b in row.bins)
        lines.append(f"| {row.run} | {means} | {diffs} |")
    ns = ", ".join(f"{b.label} {b.n}" for b in rows[0].bins) if rows else ""
    return (f"Rotation error (deg) on the same cases (n: {ns}); the reference, "
            f"{reference}, has means "
            + ", ".join(f"{b.mean_a:.2f}" for b in rows[0].bins) + ".\n\n" + "\n".join(lines)
            if rows else "\n".join(lines))


def plot(reference: str, rows: list[ScreenRow], path: Path) -> None:
    """One panel per bin: each run's difference from the reference with its interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SCREEN_BINS), figsize=(4 * len(SCREEN_BINS),
                                                            1.2 + 0.4 * len(rows)), sharey=True)
    y = np.arange(len(rows))
    for k, ax in enumerate(axes):
        bins = [row.bins[k] for row in rows]
        diff = np.array([b.diff for b in bins])
        ax.errorbar(diff, y, xerr=[diff - [b.ci_lo for b in bins], [b.ci_hi for b in bins] - diff],
                    fmt="o", capsize=3)
        ax.axvline(0, color="grey", lw=1)
        ax.set(title=f"O bin {SCREEN_BINS[k][0]} (n = {bins[0].n})",
               xlabel=f"run - {reference} (deg)")
    axes[0].set_yticks(y, [row.run for row in rows])
    axes[0].invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("reference", type=Path, help="samples.csv of the reference run")
    p.add_argument("runs", type=Path, nargs="+", help="samples.csv of each run to compare")
    p.add_argument("--json", type=Path, help="also write the rows here")
    p.add_argument("--plot", type=Path, help="also draw the differences here (PNG)")
    args = p.parse_args(argv)
    try:
        for flag, out in (("--json", args.json), ("--plot", args.plot)):
            if out and not out.parent.is_dir():
                raise InputError(f"{flag} {out}: its folder does not exist")
        reference, rows = screen(args.reference, args.runs)
    except InputError as exc:
        print(f"screen_table: {exc}", file=sys.stderr)
        return 2
    print(markdown(reference, rows))
    if args.json:
        args.json.write_text(json.dumps(
            {"reference": {"run": reference, "samples": str(args.reference)},
             "runs": [{"run": r.run, "method": r.method,
                       "bins": [b.to_json() for b in r.bins]} for r in rows]},
            indent=1) + "\n")
    if args.plot:
        plot(reference, rows, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
