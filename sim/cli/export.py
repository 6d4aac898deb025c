"""``sim-export --format ycbv|bop DATASET OUT``: a synthetic dataset in another layout.

    sim-export --format ycbv data/drill exports/ycbv          # YCB-Video, DenseFusion-readable
    sim-export --format bop data/drill exports/bop/ycbv       # BOP scene-wise, train_pbr
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.core.errors import ExportError, fail
from sim.dataset.shards import ShardError
from sim.formats.bop_writer import BOPExportConfig, export_bop
from sim.formats.ycbv_writer import YCBVExportConfig, export_ycbv


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sim-export", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--format", choices=["ycbv", "bop"], required=True)
    parser.add_argument("dataset", type=Path, metavar="DATASET")
    parser.add_argument("out", type=Path, metavar="OUT")
    parser.add_argument("--frames-per-sequence", "--frames-per-scene", type=int, default=None,
                        dest="frames_per_sequence", metavar="N",
                        help="frames per YCB-Video sequence (default 1000, or more so that "
                             "camera-1 frames fit 0000-0059) or BOP scene (default 1000)")
    parser.add_argument("--test-fraction", type=float, default=0.2,
                        help="ycbv: share of the sequences listed in val.txt and keyframe.txt")
    parser.add_argument("--other-intrinsics-ok", action="store_true",
                        help="ycbv: export frames of neither YCB-Video camera without a warning")
    parser.add_argument("--split", default="train_pbr",
                        help="bop: the split folder (default train_pbr)")
    args = parser.parse_args(argv)
    try:
        if args.format == "ycbv":
            frames = export_ycbv(args.dataset, args.out, YCBVExportConfig(
                args.frames_per_sequence, args.test_fraction, args.other_intrinsics_ok))
            layout = "the YCB-Video layout"
        elif args.format == "bop":
            per_scene = 1000 if args.frames_per_sequence is None else args.frames_per_sequence
            frames = export_bop(args.dataset, args.out, BOPExportConfig(args.split, per_scene))
            layout = f"BOP's layout ({args.split})"
        else:
            raise AssertionError(args.format)
    except (ExportError, ShardError) as exc:
        return fail("sim-export", exc)
    print(f"sim-export: wrote {frames} frames in {layout} to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
