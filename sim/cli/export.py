"""``sim-export --format ycbv DATASET OUT``: a synthetic dataset in another layout."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.export_ycbv import export_ycbv


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sim-export", description=__doc__)
    parser.add_argument("--format", choices=["ycbv"], required=True)
    parser.add_argument("dataset", type=Path, metavar="DATASET")
    parser.add_argument("out", type=Path, metavar="OUT")
    args = parser.parse_args(argv)
    if not (args.dataset / "manifest.json").exists():
        print(f"sim-export: error: {args.dataset}: no manifest.json (not a sim-generate "
              "dataset)", file=sys.stderr)
        return 2
    frames = export_ycbv(args.dataset, args.out)
    print(f"sim-export: wrote {frames} frames in the YCB-Video layout to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
