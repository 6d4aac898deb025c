"""The generator's flags, shared by sim-generate and sim-sweep."""

from __future__ import annotations

import argparse

from sim.annotate.depth_models import DEPTH_NOISE_MODELS


def add_generate_flags(parser: argparse.ArgumentParser) -> None:
    """sim-generate's options. Every default is None: unset flags leave the config file's."""
    add = parser.add_argument
    add("--config", metavar="FILE", help="YAML or JSON file with these options (flags win)")
    add("--objects", metavar="NAMES", help="target objects, comma-separated (e.g. drill)")
    add("--frames", type=int, help="frames in the dataset (default 1000)")
    add("--out", metavar="DIR", help="dataset folder")
    add("--seed", type=int, help="random seed (default 0)")
    add("--workers", type=int, help="worker processes (default: all cores)")
    add("--frames-per-shard", type=int, help="frames per HDF5 shard (default 200)")
    add("--views-per-scene", type=int, help="camera views per settled scene (default 25)")
    add("--distractors", metavar="MIN:MAX", help="distractors per scene (default 3:8)")
    add("--assets", metavar="DIR", help="YCB-Video or BOP models folder beside the built-ins")
    add("--modalities", metavar="LIST",
        help="some of rgb,depth,instance,points,amodal (default all but amodal)")
    add("--depth-noise", nargs="?", const="structured-light", choices=DEPTH_NOISE_MODELS,
        metavar="MODEL",
        help="depth sensor model: none (default), structured-light (the flag alone: shadows "
             "beside near surfaces, holes on dark surfaces, disparity steps, axial noise; "
             "fitted to real frames) or edge-dropout (axial noise, random drops at edges and "
             "grazing angles: the model of datasets made before the choice)")
    add("--shading", choices=["flat", "realistic"], help="RGB shading (default flat)")
    add("--support", choices=["random", "table", "bin"], help="what objects rest on")
    add("--placement", choices=["drop", "upright"],
        help="objects dropped at random orientations (default), or stood on their bases with "
             "a random yaw, then settled")
    add("--max-points", type=int, help="points stored per target segment (default 2048)")
    add("--backend", choices=["local", "ray"], help="process pool here, or a Ray cluster")
    add("--ray-address", metavar="ADDR", help="Ray cluster address (e.g. auto)")
    add("--occlusion", metavar="LO:HI", help="every target's occlusion factor in [LO, HI]")
    add("--occlusion-dist", metavar="uniform:LO:HI",
        help="target occlusion spread evenly over [LO, HI] (stratified)")
    add("--occlusion-tolerance", type=float,
        help="half width of each uniform level's band (default 0.025)")
    add("--occlusion-variant", choices=["inframe", "trunc"],
        help="which O is controlled: in-frame (default) or truncation-aware")
    add("--occluder", choices=["auto", "resting", "floating"],
        help="occluders rest on the support, float, or auto: resting, else floating")
    add("--allow-version-change", action="store_const", const=True,
        help="resume a dataset made with other package versions or another GL renderer "
             "(refused by default: the data would mix; the change is recorded in the manifest)")
    add("--camera", metavar="ycbv1|ycbv2|ycbv|FILE",
        help="YCB-Video camera 1 (default) or 2, ycbv: each scene one of the two (half and "
             "half by seed), or a BOP camera.json or JSON/YAML file with fx, fy, cx, cy, width, "
             "height")
    add("--scenes", metavar="FILE",
        help="render exactly the scenes of a scene file (a dataset's scenes.jsonl.gz): the "
             "same poses and instance tables on any machine; its options come from the file")
    add("--compression", choices=["gzip", "lzf", "zstd"],
        help="image codec: gzip (default, any HDF5 reader), lzf (faster, larger files, "
             "plain h5py), zstd (fastest and smallest; needs hdf5plugin to write and read)")


def generate_options(args: argparse.Namespace) -> dict:
    keys = ("objects", "frames", "out", "seed", "workers", "frames_per_shard",
            "views_per_scene", "distractors", "assets", "modalities", "depth_noise", "shading",
            "support", "placement", "max_points", "backend", "ray_address", "occlusion",
            "occlusion_dist", "occlusion_tolerance", "occlusion_variant", "occluder",
            "compression", "camera")
    return {k: getattr(args, k) for k in keys}
