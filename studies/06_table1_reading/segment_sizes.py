"""How many points the target segments of a dataset hold, by occlusion bin: the share with
fewer than the network's n, whose n points are then drawn with replacement (learn/data.py,
``sample_points``), so that DG's k neighbours hold duplicates. Shards store at most
``--max-points`` (2048 by default) points a segment (docs/generating.md).

    .venv/bin/python -m studies.06_table1_reading.segment_sizes \
        --data data/drill_test --object drill [--points 256]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from eval.binning import FINE_BINS, PAPER_BINS, in_bin
from learn.data import DataError, SegmentOptions, ShardSegments
from sim.assets.asset import AssetError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--object", required=True)
    p.add_argument("--points", type=int, default=256, help="the network's n")
    args = p.parse_args(argv)
    try:
        ds = ShardSegments(args.data, args.object, SegmentOptions(min_points=1))
    except (DataError, AssetError, OSError) as exc:
        print(f"segment_sizes: {exc}", file=sys.stderr)
        return 2
    sizes = np.array([len(ds.stored_points(i)) for i in range(len(ds.items))])
    occlusion = np.array([item.occlusion for item in ds.items])
    print(f"{args.data}, {args.object}: stored points per target segment (n = {args.points})\n")
    print(f"| O bin | segments | median | 10th percentile | under {args.points} |")
    print("|---|---|---|---|---|")
    for label, lo, hi in PAPER_BINS + FINE_BINS:
        s = sizes[in_bin(occlusion, lo, hi)]
        if len(s):
            under = s < args.points
            print(f"| {label} | {len(s)} | {np.median(s):.0f} | {np.percentile(s, 10):.0f} "
                  f"| {np.count_nonzero(under)} ({100 * np.mean(under):.1f} %) |")
        else:
            print(f"| {label} | 0 | | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
