"""``sim-generate``: a sharded HDF5 dataset of cluttered scenes with exact occlusion.

    sim-generate --objects drill --frames 80000 --out data/drill

Rerunning the same command resumes (complete shards are kept); more --frames extends.

    sim-generate --scenes data/drill/scenes.jsonl.gz --out data/drill-again

renders exactly the scenes of a dataset's scene file: no physics, no random draw.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from sim.assets import AssetError, load_catalog
from sim.cli.common import add_generate_flags, generate_options
from sim.core.errors import ConfigError
from sim.dataset.instances import target_occlusion
from sim.generate.config import GenerateConfig, build_config, load_config_file
from sim.generate.driver import GenerateError, run
from sim.generate.progress import GenerateProgress


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="sim-generate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_generate_flags(parser)
    args = parser.parse_args(argv)
    try:
        if args.scenes:
            config = scene_file_config(args)
        else:
            config = build_config(load_config_file(args.config) if args.config else {},
                                  generate_options(args))
        check_objects(config)
        generate_with_progress(config, ["sim-generate", *argv],
                               bool(args.allow_version_change))
    except (ConfigError, AssetError, GenerateError) as exc:
        print(f"sim-generate: error: {exc}", file=sys.stderr)
        return 2 if not isinstance(exc, GenerateError) else 1
    print(summary(Path(config.out), config.num_shards))
    return 0


#: the options a replay (--scenes) takes from its command line; the others from the file
REPLAY_OPTIONS = ("out", "workers", "compression", "assets", "backend", "ray_address")


def scene_file_config(args: argparse.Namespace) -> GenerateConfig:
    """The config of ``--scenes FILE --out DIR``; ConfigError naming a data option given
    beside it (the scene file decides those) or a missing --out."""
    given = [k for k, v in generate_options(args).items() if v is not None
             and k not in REPLAY_OPTIONS] + (["config"] if args.config else [])
    if given:
        flag = "--" + given[0].replace("_", "-")
        raise ConfigError(f"--scenes {args.scenes}: {flag} is the scene file's to decide; "
                          "leave it out")
    if not args.out:
        raise ConfigError(f"--scenes {args.scenes}: give the dataset folder with --out DIR")
    from sim.generate.replay import replay_config  # late: it builds the models to check them

    config = replay_config(args.scenes, args.out, args.workers, args.compression, args.assets)
    if args.backend or args.ray_address:
        config = replace(config, backend=args.backend or config.backend,
                         ray_address=args.ray_address)
    return config


def check_objects(config: GenerateConfig) -> None:
    """AssetError naming an object of ``--objects`` that the catalogue does not hold."""
    catalog = load_catalog(config.assets)
    for name in config.objects:
        catalog.resolve(name)


def generate_with_progress(config: GenerateConfig, command: list[str],
                           allow_version_change: bool = False) -> None:
    """The driver's run with a progress bar (frames, rate, ETA)."""
    progress = GenerateProgress(config)
    try:
        run(config, command, on_frames=progress.on_frames, on_plan=progress.on_plan,
            allow_version_change=allow_version_change)
    finally:
        progress.close()


def summary(out: Path, shards: int) -> str:
    occ = target_occlusion(out)
    size = sum(p.stat().st_size for p in out.glob("shard-*.h5"))
    hist, edges = np.histogram(occ, bins=10, range=(0, 1))
    lines = [f"{out}: {len(occ)} target instances in {shards} shards, {size / 1e6:.1f} MB",
             "target occlusion O (in-frame):"]
    for n, lo in zip(hist, edges[:-1]):
        bar = "#" * int(round(40 * n / max(1, hist.max())))
        lines.append(f"  {lo:.1f}-{lo + 0.1:.1f} {n:7d} {bar}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
