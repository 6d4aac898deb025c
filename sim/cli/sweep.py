"""``sim-sweep``: one dataset per occlusion level, for curves of error against occlusion.

    sim-sweep --objects drill --levels 0,0.1,0.2,0.3,0.4,0.5,0.6 --frames-per-level 500 \\
              --tolerance 0.025 --out data/drill_sweep

Each level L becomes DIR/O_L.LL, a sim-generate dataset with --occlusion L-tol:L+tol (the other
sim-generate flags apply to every level); DIR/sweep.json lists them with the occlusion achieved.
Rerunning the same command resumes: complete levels and shards are kept.

Occluders: without --occluder, every level is generated with resting occluders only, so that
levels differ in occlusion and not in scene statistics; a level above 0 where more than 10% of
the targets miss the band (resting occluders cannot reach it) is generated again with
--occluder auto (floating occluders where resting ones fail; the resting attempt is kept in
O_L.LL-resting). sweep.json and the table say which mode each level used and how many frames
used no, a resting or a floating occluder. --occluder MODE uses MODE for every level.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.assets import AssetError
from sim.cli.common import add_generate_flags, generate_options
from sim.cli.generate import check_objects, generate_with_progress, summary
from sim.core.errors import ConfigError, fail
from sim.dataset.sweep_file import sweep_table
from sim.generate.config import GenerateConfig, build_config, load_config_file
from sim.generate.driver import GenerateError
from sim.generate.sweep import SweepConfig, run_sweep


def parse_levels(text: str) -> tuple[float, ...]:
    try:
        levels = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        levels = []
    if not levels or any(not 0.0 <= v <= 1.0 for v in levels):
        raise ConfigError(f"--levels {text}: expected comma-separated values in [0, 1]")
    return tuple(sorted(set(levels)))


def sweep_config(args: argparse.Namespace) -> SweepConfig:
    """The sweep the flags ask for; ConfigError naming a bad flag."""
    levels = parse_levels(args.levels)
    if args.out is None:
        raise ConfigError("--out: give the sweep folder")
    if args.frames is not None or args.occlusion or args.occlusion_dist:
        raise ConfigError("--frames, --occlusion, --occlusion-dist: sim-sweep sets them per "
                          "level (use --frames-per-level and --levels)")
    if args.frames_per_level < 1:
        raise ConfigError(f"--frames-per-level {args.frames_per_level}: expected >= 1")
    if not 0.0 < args.tolerance <= 0.5:
        raise ConfigError(f"--tolerance {args.tolerance}: expected a value in (0, 0.5]")
    base = build_config(load_config_file(args.config) if args.config else {},
                        generate_options(args))
    return SweepConfig(base, levels, args.frames_per_level, args.tolerance, Path(args.out),
                       args.occluder)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="sim-sweep", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_generate_flags(parser)
    parser.add_argument("--levels", required=True, metavar="L1,L2,...")
    parser.add_argument("--frames-per-level", type=int, required=True)
    parser.add_argument("--tolerance", type=float, default=0.025,
                        help="|O - level| allowed (default 0.025)")
    args = parser.parse_args(argv)
    command = ["sim-sweep", *argv]

    def generate(config: GenerateConfig) -> None:
        generate_with_progress(config, command,
                               allow_version_change=bool(args.allow_version_change))
        print(summary(Path(config.out), config.num_shards))

    try:
        sweep = sweep_config(args)
        check_objects(sweep.base)
        index = run_sweep(sweep, command, generate)
    except (ConfigError, AssetError) as exc:
        return fail("sim-sweep", exc)
    except GenerateError as exc:
        print(f"sim-sweep: error: {exc}", file=sys.stderr)
        return 1
    print(sweep_table(index))
    return 0


if __name__ == "__main__":
    sys.exit(main())
