"""Compare two methods case by case on one test set, per occlusion bin (eval/paired.py): the
mean paired difference B - A with its 95% bootstrap interval, the share of cases where B is
better and the sign test's p. Prints a Markdown table; ``--json`` writes the rows.

    .venv/bin/python scripts/paired_compare.py reports/pn/samples.csv reports/dg/samples.csv \
        [--method-a NAME] [--method-b NAME] [--json out.json]

Each CSV is eval-run's samples.csv; a method is picked by name when the file holds several
(default: the file's first). Cases are paired by frame_id; both files must hold the same cases.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from eval.binning import FINE_BINS, PAPER_BINS
from eval.paired import paired_bins


class InputError(ValueError):
    pass


def read_errors(path: Path, method: str | None, flag: str) -> tuple[str, dict[str, tuple]]:
    """(method, {frame_id: (occlusion, rot_err_deg)}) of one samples.csv."""
    try:
        rows = list(csv.DictReader(open(path)))
        method = method or rows[0]["method"]
        cases = {r["frame_id"]: (float(r["occlusion"]), float(r["rot_err_deg"]))
                 for r in rows if r["method"] == method}
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise InputError(f"{flag} {path}: expected eval-run's samples.csv ({exc!r})") from exc
    if not cases:
        raise InputError(f"{flag} {path}: no rows of method {method!r}")
    return method, cases


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", type=Path, help="samples.csv of method A")
    p.add_argument("b", type=Path, help="samples.csv of method B")
    p.add_argument("--method-a")
    p.add_argument("--method-b")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    try:
        name_a, a = read_errors(args.a, args.method_a, "A")
        name_b, b = read_errors(args.b, args.method_b, "B")
        if a.keys() != b.keys():
            raise InputError(f"{args.a} and {args.b}: not the same cases "
                             f"({len(a.keys() ^ b.keys())} frame ids in one only)")
    except InputError as exc:
        print(f"paired_compare: {exc}", file=sys.stderr)
        return 2
    ids = sorted(a)
    occlusion = np.array([a[i][0] for i in ids])
    rows = paired_bins(np.array([a[i][1] for i in ids]), np.array([b[i][1] for i in ids]),
                       occlusion, PAPER_BINS + FINE_BINS)
    print(f"A = {name_a} ({args.a}), B = {name_b} ({args.b}); rotation error, degrees\n")
    print("| O bin | n | A mean | B mean | B - A (95% CI) | B better on | sign p | mean verdict |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.label} | {r.n} | {r.mean_a:.2f} | {r.mean_b:.2f} | {r.diff:+.2f} "
              f"[{r.ci_lo:+.2f}, {r.ci_hi:+.2f}] | {100 * r.b_better:.0f} % | {r.sign_p:.2g} "
              f"| {r.verdict} |")
    if args.json:
        args.json.write_text(json.dumps(
            {"a": {"method": name_a, "samples": str(args.a)},
             "b": {"method": name_b, "samples": str(args.b)},
             "bins": [asdict(r) | {"verdict": r.verdict} for r in rows]}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
