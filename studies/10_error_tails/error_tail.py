"""The shape of one method's errors in one of the paper's bins, low O (< 0.2, the default) or
moderate (>= 0.2), in eval-run's samples.csv: median, 90th percentile and the shares over 30,
90 and 150 degrees (studies/10_error_tails/README.md).

    .venv/bin/python -m studies.10_error_tails.error_tail \
        reports/table1/pn_drill_real-scan/samples.csv \
        [--method NAME] [--bin moderate]

The method is the file's first unless ``--method`` names another (a report of several
checkpoints, or with PoseCNN's rows, holds several).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from eval.samples import SamplesError, read_samples


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("samples", type=Path, help="eval-run's samples.csv")
    p.add_argument("--method", help="the method to read (default: the file's first)")
    p.add_argument("--bin", choices=("low", "moderate"), default="low",
                   help="the paper's bin: O < 0.2 (default) or O >= 0.2")
    args = p.parse_args(argv)
    try:
        scores = read_samples(args.samples, args.method)
    except SamplesError as exc:
        print(f"error_tail: {exc}", file=sys.stderr)
        return 2
    err = np.array([s.rot_err_deg for s in scores])
    occ = np.clip([s.occlusion for s in scores], 0, 1)
    in_bin, bounds = (occ < 0.2, "O < 0.2") if args.bin == "low" else (occ >= 0.2, "O >= 0.2")
    e = err[in_bin & np.isfinite(err)]
    if not len(e):
        print(f"error_tail: {args.samples}: method {scores[0].method!r} has no case with a "
              f"pose at {bounds}", file=sys.stderr)
        return 2
    print(f"{scores[0].method}, {args.bin} O: n {len(e)}, median {np.median(e):.1f}, "
          f"90 % {np.percentile(e, 90):.1f}, "
          + ", ".join(f"over {t}: {100 * np.mean(e > t):.1f} %" for t in (30, 90, 150)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
