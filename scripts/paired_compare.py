"""Compare two methods case by case on one test set, per occlusion bin (eval/paired.py): the
mean paired difference B - A with its 95% bootstrap interval, the share of cases where B is
better and the sign test's p. Prints a Markdown table; ``--json`` writes the rows, ``--plot``
both figures by fine bin of O.

    .venv/bin/python scripts/paired_compare.py reports/pn/samples.csv reports/dg/samples.csv \
        [--method-a NAME] [--method-b NAME] [--error rot_err_sym_deg] [--json out.json] \
        [--plot out.png]

Each CSV is eval-run's samples.csv; a method is picked by name when the file holds several
(default: the file's first). Cases are paired by (frame_id, group): a sim-sweep set repeats a
frame id at every level, in another group; both files must hold the same cases.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from eval.binning import FINE_BINS, PAPER_BINS
from eval.paired import (
    PairedDifference,
    PairingError,
    check_output_folders,
    check_same_cases,
    paired_bins,
    read_errors,
)
from eval.results import ROTATION_ERRORS


def plot(rows: list[PairedDifference], name_a: str, name_b: str, path: Path) -> None:
    """Two panels by fine bin of O: B - A with its 95% interval, and the share of cases where
    B is better (50 %: as often better as worse)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fine = [r for r in rows if r.label in {label for label, _, _ in FINE_BINS} and r.n > 0]
    x = np.array([(r.lo + r.hi) / 2 for r in fine])
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    diff = np.array([r.diff for r in fine])
    left.errorbar(x, diff, yerr=[diff - [r.ci_lo for r in fine], [r.ci_hi for r in fine] - diff],
                  fmt="o", capsize=3)
    left.axhline(0, color="grey", lw=1)
    left.set(xlabel="occlusion O (bin centre)", ylabel=f"{name_b} - {name_a} (deg)",
             title="mean paired difference, 95 % bootstrap interval")
    right.bar(x, [100 * r.b_better for r in fine], width=0.08)
    right.axhline(50, color="grey", lw=1)
    for xi, r in zip(x, fine):
        right.annotate(f"n={r.n}", (xi, 2), ha="center", fontsize=7, rotation=90)
    right.set(xlabel="occlusion O (bin centre)", ylabel=f"cases {name_b} is better (%)",
              ylim=(0, 100), title=f"where {name_b} beats {name_a}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", type=Path, help="samples.csv of method A")
    p.add_argument("b", type=Path, help="samples.csv of method B")
    p.add_argument("--method-a", help="the method of A's file (default: its first)")
    p.add_argument("--method-b", help="the method of B's file (default: its first)")
    p.add_argument("--error", choices=ROTATION_ERRORS, default="rot_err_deg",
                   help="the plain rotation error (default) or the symmetry-aware one")
    p.add_argument("--json", type=Path, help="also write the rows here")
    p.add_argument("--plot", type=Path, help="also draw the fine bins here (PNG)")
    args = p.parse_args(argv)
    try:
        name_a, a = read_errors(args.a, args.method_a, "A", args.error)
        name_b, b = read_errors(args.b, args.method_b, "B", args.error)
        check_same_cases(a, b, args.a, args.b)
        check_output_folders({"--json": args.json, "--plot": args.plot})
    except PairingError as exc:
        print(f"paired_compare: {exc}", file=sys.stderr)
        return 2
    ids = sorted(a)
    occlusion = np.array([a[i][0] for i in ids])
    rows = paired_bins(np.array([a[i][1] for i in ids]), np.array([b[i][1] for i in ids]),
                       occlusion, [*PAPER_BINS, ("all", 0.0, 1.0), *FINE_BINS])
    print(f"A = {name_a} ({args.a}), B = {name_b} ({args.b}); {args.error}, degrees\n")
    print("| O bin | n | misses A / B | A mean | B mean | B - A (95% CI) | B better on | sign p "
          "| mean verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if not r.n:  # an empty bin (a sweep's O stops at its top level)
            print(f"| {r.label} | 0 | {r.misses_a} / {r.misses_b} | no pairs | | | | | |")
            continue
        print(f"| {r.label} | {r.n} | {r.misses_a} / {r.misses_b} | {r.mean_a:.2f} "
              f"| {r.mean_b:.2f} | {r.diff:+.2f} [{r.ci_lo:+.2f}, {r.ci_hi:+.2f}] "
              f"| {100 * r.b_better:.0f} % | {r.sign_p:.2g} | {r.verdict} |")
    if args.json:
        args.json.write_text(json.dumps(
            {"a": {"method": name_a, "samples": str(args.a)},
             "b": {"method": name_b, "samples": str(args.b)},
             "bins": [r.to_json() for r in rows]}, indent=1) + "\n")
    if args.plot:
        plot(rows, name_a, name_b, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
