"""Several runs against one reference on the same test cases, as a screen of variants reads
(studies/table1_studies.sh's DG screen): per run its means in the low and moderate bins and
over 0.2 <= O < 0.5, and its mean paired difference from the reference in each of them, with
the 95 % bootstrap interval and the share of cases it is better on (eval/paired.py, as
scripts/paired_compare.py gives for one pair). Prints a Markdown table; ``--json`` writes the
rows, ``--plot`` draws the differences with their intervals, one panel per bin.

    .venv/bin/python -m studies.09_dg_against_pn.screen_table \
        WORK/reports/screen5/dg_drill/samples.csv \
        WORK/reports/screen5/dg_drill_*/samples.csv WORK/reports/screen5/pn_drill/samples.csv \
        [--error rot_err_sym_deg] [--json screen.json] [--plot screen.png]

Each file is eval-run's samples.csv, its run named by its folder; each file's first method
is read. Every file must hold exactly the reference's cases. A case that a run missed (no
pose) is counted in that run's misses, one the reference missed in the reference's line, and
either leaves the run's pairs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from eval.binning import PAPER_BINS, in_bin
from eval.paired import (
    PairedDifference,
    PairingError,
    check_output_folders,
    check_same_cases,
    paired_bins,
    read_errors,
)
from eval.results import ROTATION_ERRORS

#: The bins a variant is read on: the paper's two, and the moderate part its figure speaks for.
SCREEN_BINS = [*PAPER_BINS, ("0.2-0.5", 0.2, 0.5)]


@dataclass(frozen=True)
class ReferenceBin:
    """The reference alone in one bin: its cases, its misses among them, and its mean error
    (deg) over the cases with a pose."""

    label: str
    n: int
    misses: int
    mean: float


@dataclass(frozen=True)
class ScreenRow:
    """One run: its name (its samples.csv's folder), method, misses over all cases, and per
    bin of SCREEN_BINS its paired statistics against the reference over the cases both have
    a pose for (mean_a: the reference's, mean_b: the run's)."""

    run: str
    method: str
    misses: int
    bins: list[PairedDifference]


@dataclass(frozen=True)
class Screen:
    """A screen: the error read (``rot_err_deg`` or ``rot_err_sym_deg``), the reference's name
    and bins, and a row per run."""

    error: str
    reference: str
    reference_bins: list[ReferenceBin]
    rows: list[ScreenRow]


def screen(reference: Path, runs: list[Path], error: str = "rot_err_deg") -> Screen:
    """The reference's bins and a row per run, over the reference's cases, on ``error``."""
    _, ref = read_errors(reference, None, "REFERENCE", error)
    ids = sorted(ref)
    occlusion = np.array([ref[i][0] for i in ids])
    err_ref = np.array([ref[i][1] for i in ids])
    ref_bins = []
    for label, lo, hi in SCREEN_BINS:
        e = err_ref[in_bin(occlusion, lo, hi)]
        posed = e[np.isfinite(e)]
        ref_bins.append(ReferenceBin(label, len(e), len(e) - len(posed),
                                     float(posed.mean()) if len(posed) else math.nan))
    rows = []
    for path in runs:
        method, cases = read_errors(path, None, "RUN", error)
        check_same_cases(ref, cases, reference, path)
        err = np.array([cases[i][1] for i in ids])
        rows.append(ScreenRow(path.parent.name, method, int(np.count_nonzero(~np.isfinite(err))),
                              paired_bins(err_ref, err, occlusion, SCREEN_BINS)))
    return Screen(error, reference.parent.name, ref_bins, rows)


def markdown(result: Screen) -> str:
    """The reference's line, then a table row per run: its misses, its means and its paired
    differences from the reference per bin (both over the n cases both have a pose for)."""
    labels = [label for label, _, _ in SCREEN_BINS]
    ref = ", ".join(f"{b.label} {b.mean:.2f} (n {b.n}, {b.misses} misses)"
                    for b in result.reference_bins)
    lines = [f"{result.error} (deg). The reference, {result.reference}: {ref}. Each run's means "
             "and differences are over the n cases both have a pose for.", "",
             "| run | misses | " + " | ".join(f"{b} mean" for b in labels) + " | "
             + " | ".join(f"{b}: run - {result.reference} (95 % CI), better on, n"
                          for b in labels) + " |",
             "|---" * (2 + 2 * len(labels)) + "|"]
    for row in result.rows:
        means = " | ".join(f"{b.mean_b:.2f}" if b.n else "-" for b in row.bins)
        diffs = " | ".join(f"{b.diff:+.2f} [{b.ci_lo:+.2f}, {b.ci_hi:+.2f}], "
                           f"{100 * b.b_better:.0f} %, {b.n}" if b.n else "no pairs"
                           for b in row.bins)
        lines.append(f"| {row.run} | {row.misses} | {means} | {diffs} |")
    return "\n".join(lines)


def plot(result: Screen, path: Path) -> None:
    """One panel per bin: each run's difference from the reference with its interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result.rows
    fig, axes = plt.subplots(1, len(SCREEN_BINS), figsize=(4 * len(SCREEN_BINS),
                                                            1.2 + 0.4 * len(rows)), sharey=True)
    y = np.arange(len(rows))
    for k, ax in enumerate(axes):
        bins = [row.bins[k] for row in rows]
        diff = np.array([b.diff for b in bins])
        ax.errorbar(diff, y, xerr=[diff - [b.ci_lo for b in bins], [b.ci_hi for b in bins] - diff],
                    fmt="o", capsize=3)
        ax.axvline(0, color="grey", lw=1)
        ax.set(title=f"O bin {SCREEN_BINS[k][0]} (n = {result.reference_bins[k].n})",
               xlabel=f"run - {result.reference} (deg)")
    axes[0].set_yticks(y, [row.run for row in rows])
    axes[0].invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("reference", type=Path, help="samples.csv of the reference run")
    p.add_argument("runs", type=Path, nargs="+", help="samples.csv of each run to compare")
    p.add_argument("--error", choices=ROTATION_ERRORS, default="rot_err_deg",
                   help="the plain rotation error (default) or the symmetry-aware one")
    p.add_argument("--json", type=Path, help="also write the rows here")
    p.add_argument("--plot", type=Path, help="also draw the differences here (PNG)")
    args = p.parse_args(argv)
    try:
        check_output_folders({"--json": args.json, "--plot": args.plot})
        result = screen(args.reference, args.runs, args.error)
    except PairingError as exc:
        print(f"screen_table: {exc}", file=sys.stderr)
        return 2
    print(markdown(result))
    if args.json:
        args.json.write_text(json.dumps(
            {"error": result.error,
             "reference": {"run": result.reference, "samples": str(args.reference),
                           "bins": [{**asdict(b), "mean": None if math.isnan(b.mean)
                                     else b.mean} for b in result.reference_bins]},
             "runs": [{"run": r.run, "method": r.method, "misses": r.misses,
                       "bins": [b.to_json() for b in r.bins]} for r in result.rows]},
            indent=1) + "\n")
    if args.plot:
        plot(result, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
