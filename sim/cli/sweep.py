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
import os
import shutil
import sys
from pathlib import Path

from sim.cli.common import add_generate_flags, fail, generate_options
from sim.cli.generate import main as generate_main
from sim.sweep import (
    SCHEMA,
    achieved,
    level_band,
    level_dir,
    needs_fallback,
    read_sweep,
    sweep_table,
    write_sweep,
)


def generate_argv(options: dict) -> list[str]:
    """sim-generate flags for the options that were given (None = not given)."""
    argv = []
    for key, value in options.items():
        if value is None or key in ("frames", "out", "occlusion", "occlusion_dist", "occluder"):
            continue
        flag = "--" + key.replace("_", "-")
        argv += [flag] if value is True else [flag, str(value)]
    return argv


def parse_levels(text: str) -> list[float]:
    try:
        levels = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        levels = []
    if not levels or any(not 0.0 <= v <= 1.0 for v in levels):
        raise ValueError(f"--levels {text}: expected comma-separated values in [0, 1]")
    return sorted(set(levels))


def generate_level(common: list[str], entry: dict, folder: Path, occluder: str) -> int:
    """sim-generate one level of the sweep into ``folder`` with ``--occluder occluder``."""
    lo, hi = entry["occlusion"]
    print(f"sim-sweep: level {entry['level']:.2f} (O in [{lo:.3f}, {hi:.3f}], occluder "
          f"{occluder}) -> {folder}")
    return generate_main([*common, "--occlusion", f"{lo}:{hi}", "--occluder", occluder,
                          "--frames", str(entry["frames"]), "--out", str(folder)])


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
    try:
        levels = parse_levels(args.levels)
        if args.out is None:
            raise ValueError("--out: give the sweep folder")
        if args.frames is not None or args.occlusion or args.occlusion_dist:
            raise ValueError("--frames, --occlusion, --occlusion-dist: sim-sweep sets them per "
                             "level (use --frames-per-level and --levels)")
        if args.frames_per_level < 1:
            raise ValueError(f"--frames-per-level {args.frames_per_level}: expected >= 1")
        if not 0.0 < args.tolerance <= 0.5:
            raise ValueError(f"--tolerance {args.tolerance}: expected a value in (0, 0.5]")
    except ValueError as exc:
        return fail("sim-sweep", exc)
    root = Path(args.out)
    previous = read_sweep(root) if (root / "sweep.json").exists() else None
    if previous is not None and previous.get("tolerance") != args.tolerance:
        print(f"sim-sweep: error: --out {root}: an existing sweep with tolerance "
              f"{previous.get('tolerance')}; use another folder", file=sys.stderr)
        return 2
    sweep = {"schema": SCHEMA, "tolerance": args.tolerance, "command": ["sim-sweep", *argv],
             "levels": [{"level": v, "dir": level_dir(v), "occlusion": list(level_band(
                 v, args.tolerance)), "frames": args.frames_per_level, "status": "pending"}
                 for v in levels]}
    write_sweep(root, sweep)
    common = generate_argv(generate_options(args)) + (
        ["--config", args.config] if args.config else []) + (
        ["--allow-version-change"] if args.allow_version_change else [])
    chosen = {e["level"]: e.get("occluder") for e in (previous or {}).get("levels", [])}
    for entry in sweep["levels"]:
        folder = root / entry["dir"]
        mode = args.occluder or chosen.get(entry["level"]) or "resting"
        code = generate_level(common, entry, folder, mode)
        if code == 0 and args.occluder is None and mode == "resting" and needs_fallback(
                achieved(folder, entry["level"], args.tolerance), entry["level"],
                args.tolerance):
            kept = root / f"{entry['dir']}-resting"
            print(f"sim-sweep: level {entry['level']:.2f}: resting occluders left too many "
                  f"targets outside the band; again with --occluder auto (kept {kept})")
            if kept.exists():
                shutil.rmtree(kept)
            os.replace(folder, kept)
            mode = "auto"
            code = generate_level(common, entry, folder, mode)
        if code != 0:
            return code
        entry.update(status="complete", occluder=mode,
                     achieved=achieved(folder, entry["level"], args.tolerance))
        write_sweep(root, sweep)
    print(sweep_table(sweep))
    return 0


if __name__ == "__main__":
    sys.exit(main())
