"""``sim-generate``: a sharded HDF5 dataset of cluttered scenes with exact occlusion.

    sim-generate --objects drill --frames 80000 --out data/drill

Rerunning the same command resumes (complete shards are kept); more --frames extends.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sim.assets import AssetError, load_catalog
from sim.cli.common import add_generate_flags, generate_options
from sim.config import ConfigError, build_config, load_config_file
from sim.driver import GenerateError, StartupClock, run, target_occlusion


def main(argv: list[str] | None = None) -> int:
    startup = StartupClock()
    startup.mark("imports_s")
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="sim-generate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_generate_flags(parser)
    args = parser.parse_args(argv)
    try:
        config = build_config(load_config_file(args.config) if args.config else {},
                              generate_options(args))
        catalog = load_catalog(config.assets)
        for name in config.objects:
            catalog.resolve(name)
        startup.mark("catalogue_s")
        bar = None

        def on_plan(todo, reasons):
            nonlocal bar
            kept = [k for k in range(config.num_shards) if k not in set(todo)]
            bar = tqdm(total=config.frames, initial=sum(config.shard_frames(k) for k in kept),
                       unit="frame", desc="sim-generate", smoothing=0.05)
            damaged = [f"shard {k}: {r}" for k, r in reasons.items() if r != "missing"]
            if kept or damaged:
                tqdm.write(f"resuming: {len(kept)} complete shards kept, {len(todo)} to generate"
                           + (f" ({'; '.join(damaged)})" if damaged else ""))

        try:
            run(config, ["sim-generate", *argv], on_frames=lambda n: bar.update(n),
                on_plan=on_plan, startup=startup,
                allow_version_change=bool(args.allow_version_change))
        finally:
            if bar is not None:
                bar.close()
    except (ConfigError, AssetError, GenerateError) as exc:
        print(f"sim-generate: error: {exc}", file=sys.stderr)
        return 2 if not isinstance(exc, GenerateError) else 1
    print(summary(Path(config.out), config.num_shards))
    return 0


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
