"""``sim-bench``: render a named benchmark from its shipped scene files, or check a render.

    sim-bench rotsim-occ-v1 --out data/occ-v1                 # every object
    sim-bench rotsim-occ-v1 --out data/occ-v1 --only drill    # one object's parts
    sim-bench rotsim-occ-v1 --check data/occ-v1 [--only drill]
    eval-run --pretrained pn:drill --data data/occ-v1/035_power_drill

Rendering replays the scenes (no physics, no random draw), so the poses and O are the
published ones on any machine; rerunning resumes. ``--check`` compares a rendered folder with
the published pose digests and O (within 0.005) and names the first frame that differs (exit
1). ``--publish WORK`` is the maintainers' step: generate the parts with physics in WORK and
ship their scene files (sim/bench/definition.py).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.assets import AssetError
from sim.bench.definition import BENCHMARKS, benchmark
from sim.core.errors import ConfigError, fail
from sim.dataset.shards import ShardError
from sim.generate.driver import GenerateError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sim-bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", metavar="NAME", help=f"the benchmark ({', '.join(BENCHMARKS)})")
    job = parser.add_mutually_exclusive_group(required=True)
    job.add_argument("--out", metavar="DIR", help="render it into DIR (resumes)")
    job.add_argument("--check", metavar="DIR", help="compare a rendered DIR with the published "
                                                    "poses and O")
    job.add_argument("--publish", metavar="WORK", help=argparse.SUPPRESS)
    parser.add_argument("--only", metavar="OBJECT", help="one object's parts (e.g. drill)")
    parser.add_argument("--workers", type=int, default=0, help="worker processes (default: "
                                                               "all cores)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    from sim.bench.render import check, publish, render  # late: the renderer's imports

    try:
        bench = benchmark(args.name)
        parts = bench.select(args.only)
        if args.publish:
            print(f"sim-bench: wrote {publish(bench, Path(args.publish), parts, args.workers)}")
        elif args.out:
            render(bench, Path(args.out), parts, args.workers)
            frames = sum(p.options["frames"] for p in parts)
            print(f"sim-bench: {bench.label()} in {args.out} ({frames} frames); score an object "
                  f"with eval-run --data {Path(args.out) / parts[0].object} ...")
        else:
            if not Path(args.check).is_dir():
                raise ConfigError(f"--check {args.check}: no such folder (render it with "
                                  f"sim-bench {args.name} --out {args.check})")
            diff = check(bench, Path(args.check), parts)
            if diff is not None:
                print(f"sim-bench: {args.check} differs from {bench.label()}: {diff}",
                      file=sys.stderr)
                return 1
            print(f"sim-bench: {args.check} matches {bench.label()} ({len(parts)} parts: "
                  "poses identical, O within 0.005)")
    except (ConfigError, AssetError, GenerateError, ShardError) as exc:
        return fail("sim-bench", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
