"""``learn-train``: train a PN or DG rotation regressor for one object.

    learn-train --data data/drill --object drill --arch pn --out runs/drill_pn
    learn-train --ycbv YCB_Video_Dataset --with-syn --object drill --arch dg --out runs/dg
    learn-train --bop bop/ycbv --split train_pbr --object drill --arch pn --out runs/pbr
    torchrun --nproc_per_node=2 -m learn.cli --data data/drill --object drill --out runs/ddp

Rerun with --resume to continue a stopped run exactly where its last checkpoint left it.
"""

from __future__ import annotations

import argparse
import sys

from learn.checkpoint import CheckpointError
from learn.data import DataError
from learn.distributed import init_world
from learn.train import Run, TrainConfig
from sim.assets import AssetError
from sim.config import ConfigError, parse_pair
from sim.formats.bop_reader import BOPError
from sim.formats.ycbv_reader import YCBVError


def build_parser() -> argparse.ArgumentParser:
    d = TrainConfig("", "")
    p = argparse.ArgumentParser(prog="learn-train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add = p.add_argument
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", metavar="DIR", help="a sim-generate dataset")
    src.add_argument("--ycbv", metavar="ROOT", help="a YCB-Video root (real training frames)")
    src.add_argument("--bop", metavar="ROOT", help="a BOP dataset (e.g. bop/ycbv), with --split")
    add("--split", default=d.split, help="YCB-Video frame list to train on (default train), or "
        "the BOP split folder (train_pbr, train_real, ...)")
    add("--with-syn", action="store_true", help="add YCB-Video's data_syn frames")
    add("--object", required=True, help="the object (name or alias, e.g. drill)")
    add("--arch", choices=["pn", "dg"], default=d.arch)
    add("--out", required=True, metavar="RUN", help="run folder (checkpoints and logs)")
    add("--epochs", type=int, default=d.epochs)
    add("--batch-size", type=int, default=d.batch_size, help="global batch (all processes)")
    add("--lr", type=float, default=d.lr)
    add("--points", type=int, default=d.points, help="points sampled per segment")
    add("--k", type=int, default=d.k, help="DG's neighbours")
    add("--width", type=float, default=d.width, help="channel multiplier (1 = the paper's)")
    add("--rotation-output", choices=["axis_angle", "6d"], default=d.rotation_output)
    add("--loss", choices=["geodesic", "symmetric"], default=d.loss)
    add("--translation", choices=["gt", "centroid"], default=d.translation,
        help="translation removed from the points")
    add("--min-points", type=int, default=d.min_points, help="smallest segment used")
    add("--occlusion", default="0:1", metavar="LO:HI", help="occlusion range used")
    add("--mask-px", type=int, default=d.mask_px, help="augment: erode/dilate masks up to N px")
    add("--bleed", type=float, default=d.bleed, help="augment: fraction of neighbour points")
    add("--centroid-sigma", type=float, default=d.centroid_sigma,
        help="augment: translation error (metres)")
    add("--val-fraction", type=float, default=d.val_fraction,
        help="shards or sequences held out for validation")
    add("--limit", type=int, help="use only the first N training segments")
    add("--seed", type=int, default=d.seed)
    add("--workers", type=int, default=d.workers, help="DataLoader processes per rank")
    add("--resume", action="store_true", help="continue the run in --out")
    add("--device", default=d.device, help="auto (a GPU when there is one), cpu or cuda")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        options = vars(args)
        options["occlusion"] = parse_pair(args.occlusion, "--occlusion")
        for flag in ("epochs", "batch_size", "points", "k"):
            if options[flag] < 1:
                raise DataError(f"--{flag.replace('_', '-')} {options[flag]}: expected >= 1")
        world = init_world(args.device)
        history = Run(TrainConfig(**options), world).fit()
    except (DataError, ConfigError, CheckpointError, AssetError, YCBVError, BOPError,
            KeyError) as exc:
        print(f"learn-train: error: {exc}", file=sys.stderr)
        return 2
    if world.is_main and history:
        last = history[-1]
        print(f"learn-train: {len(history)} epochs, train loss {last['train_loss_deg']:.2f} deg, "
              f"val error {last['val_error_deg']:.2f} deg; checkpoints in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
