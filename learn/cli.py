"""``learn-train``: train a PN or DG rotation regressor for one object.

    learn-train --data data/drill --object drill --arch pn --out runs/drill_pn
    learn-train --ycbv YCB_Video_Dataset --with-syn --object drill --arch dg --out runs/dg
    learn-train --bop bop/ycbv --split train_pbr --object drill --arch pn --out runs/pbr
    torchrun --nproc_per_node=2 -m learn.cli --data data/drill --object drill --out runs/ddp

Rerun with --resume to continue a stopped run exactly where its last checkpoint left it.
The default recipe (``stable``) and the paper's (``--recipe paper``) are compared in
docs/learning.md; every checkpoint records its recipe and the hash of its settings.
"""

from __future__ import annotations

import argparse
import sys
from types import SimpleNamespace
from typing import get_args

from learn.checkpoint import CheckpointError
from learn.config import (
    RECIPES,
    Arch,
    Device,
    DGCNNVariant,
    LossKind,
    Pool,
    Recipe,
    RotationOutput,
    Schedule,
    TrainConfig,
    Translation,
)
from learn.data import DataError
from learn.distributed import init_world
from learn.kernels import check_backend as check_kernel_backend
from learn.memory import keep_freed_memory
from learn.precision import Precision
from learn.train import DeviceError, Run, RunFolderError, TrainingDiverged
from sim.assets import AssetError
from sim.core.errors import ConfigError, fail
from sim.core.flags import parse_pair
from sim.formats.bop_reader import BOPError
from sim.formats.ycbv_reader import YCBVError


def build_parser() -> argparse.ArgumentParser:
    d = SimpleNamespace(**TrainConfig.of(object="", out="").to_dict())  # the defaults
    p = argparse.ArgumentParser(prog="learn-train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add = p.add_argument
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", metavar="DIR", help="a sim-generate dataset")
    add("--more-data", action="append", default=[], metavar="DIR",
        help="another sim-generate dataset of the object, mixed into --data (repeat)")
    src.add_argument("--ycbv", metavar="ROOT", help="a YCB-Video root (real training frames)")
    src.add_argument("--bop", metavar="ROOT", help="a BOP dataset (e.g. bop/ycbv), with --split")
    add("--split", default=d.split, help="YCB-Video frame list to train on (default train), or "
        "the BOP split folder (train_pbr, train_real, ...)")
    add("--with-syn", action="store_true", help="add YCB-Video's data_syn frames")
    add("--object", required=True, help="the object (name or alias, e.g. drill)")
    add("--arch", choices=get_args(Arch), default=d.arch)
    add("--out", required=True, metavar="RUN", help="run folder (checkpoints and logs)")
    add("--epochs", type=int, default=d.epochs)
    recipe = p.add_argument_group(
        "recipe", "--recipe sets these; a flag given here overrides it. " + "; ".join(
            f"{name}: " + ", ".join(f"{k} {v}" for k, v in values.items())
            for name, values in RECIPES.items()))
    recipe.add_argument("--recipe", choices=get_args(Recipe), default=d.recipe,
                        help="stable (default: warm-up, cosine decay, clipping, 6D output) or "
                        "paper (Adam lr 0.008, batch 128, constant rate, axis-angle)")
    recipe.add_argument("--batch-size", type=int, help="global batch (all processes)")
    recipe.add_argument("--lr", type=float, help="peak learning rate (Adam)")
    recipe.add_argument("--schedule", choices=get_args(Schedule),
                        help="after the warm-up: constant, or cosine decay to 0")
    recipe.add_argument("--warmup-epochs", type=float, help="linear warm-up (epochs)")
    recipe.add_argument("--clip-grad", type=float, help="max gradient norm (0 = off)")
    recipe.add_argument("--rotation-output", choices=get_args(RotationOutput))
    add("--points", type=int, default=d.points, help="points sampled per segment")
    add("--precision", choices=get_args(Precision), default=d.precision,
        help="the per-point products in float32 (default) or bfloat16 (learn/precision.py)")
    add("--pool", choices=get_args(Pool), default=d.pool,
        help="DG's global pooling: max (the paper's) or max+avg (WangYueFt/dgcnn's PyTorch)")
    add("--dgcnn", choices=get_args(DGCNNVariant), default=d.dgcnn,
        help="DG's layers: WangYueFt/dgcnn's PyTorch model (64-64-128-256, LeakyReLU; the "
             "default) or its TensorFlow one (64-64-64-128, ReLU; no input transform net)")
    add("--k", type=int, default=d.k, help="DG's neighbours")
    add("--width", type=float, default=d.width, help="channel multiplier (1 = the paper's)")
    add("--loss", choices=get_args(LossKind), default=d.loss)
    add("--translation", choices=get_args(Translation), default=d.translation,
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
    add("--device", default=d.device, choices=get_args(Device),
        help="auto (a GPU when there is one), cpu or cuda")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        keep_freed_memory()
        check_kernel_backend()
        options = vars(args)
        options["occlusion"] = parse_pair(args.occlusion, "--occlusion")
        config = TrainConfig.for_recipe(**options)  # validated there
        world = init_world(config.runtime.device)
        history = Run.create(config, world).fit()
    except (DataError, ConfigError, CheckpointError, AssetError, YCBVError, BOPError) as exc:
        return fail("learn-train", exc)
    except (TrainingDiverged, DeviceError, RunFolderError) as exc:
        print(f"learn-train: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    if world.is_main and history:
        last, recipe = history[-1], config.optimiser.recipe
        print(f"learn-train: {len(history)} epochs ({recipe} recipe), train loss "
              f"{last['train_loss_deg']:.2f} deg, val error {last['val_error_deg']:.2f} deg; "
              f"checkpoints in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
