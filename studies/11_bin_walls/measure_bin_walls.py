"""How often an object of a bin scene ends (partly) over the bin's walls, and whether it is a
target: ``build_scene`` with ``--support bin`` over many seeds, each settled object checked with
``sim/scene/clutter.py inside_walls`` (its collision hull within the inner wall faces, 3 mm of
slop). Prints a Markdown table and writes JSON.

    .venv/bin/python -m studies.11_bin_walls.measure_bin_walls --scenes 300 --json bin_walls.json

``--without-check`` settles the scenes as the generator did before it removed such objects
(the check replaced by one that finds none), for the figure before the fix; the seeds whose
scenes had an object over a wall are listed in the JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from tqdm import tqdm


def measure(scenes: int, seed: int, check: bool = True) -> dict:
    import sim.scene.clutter
    from sim.assets import load_catalog
    from sim.scene.clutter import SceneConfig, build_scene, inside_walls
    from sim.scene.physics import Physics

    if not check:
        sim.scene.clutter._over_wall = lambda *args: set()

    catalog = load_catalog()
    config = SceneConfig(support="bin")
    counts = {"scenes": 0, "objects": 0, "targets": 0, "over_wall": 0, "targets_over_wall": 0,
              "scenes_with_one_over": 0, "removed_or_redropped": 0, "seeds_over": [],
              "wall_check": check}
    start = time.perf_counter()
    with Physics(config.physics) as physics:
        for k in tqdm(range(scenes), desc="bin scenes", unit="scene"):
            scene = build_scene(catalog, config, np.random.default_rng([seed, k]), physics)
            over = [not inside_walls(a, T, scene.support)
                    for a, T in zip(scene.objects, scene.poses)]
            counts["scenes"] += 1
            counts["objects"] += len(over)
            counts["targets"] += int(scene.is_target.sum())
            counts["over_wall"] += int(sum(over))
            counts["targets_over_wall"] += int(np.sum(np.array(over) & scene.is_target))
            counts["scenes_with_one_over"] += int(any(over))
            counts["removed_or_redropped"] += scene.left_bin
            if any(over):
                counts["seeds_over"].append(k)
    counts["seconds"] = round(time.perf_counter() - start, 1)
    return counts


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default="bin_walls.json")
    p.add_argument("--without-check", action="store_true",
                   help="as before the generator removed objects over a wall")
    args = p.parse_args(argv)
    if args.scenes < 1:
        print(f"measure_bin_walls: --scenes {args.scenes}: expected >= 1", file=sys.stderr)
        return 2
    c = measure(args.scenes, args.seed, check=not args.without_check)
    print(f"wall check {'on' if c['wall_check'] else 'off'}, seed {args.seed}")
    print("| scenes | objects | over a wall | scenes with one | targets over a wall | "
          "left the bin (removed or dropped again) | seconds |\n|---|---|---|---|---|---|---|")
    print(f"| {c['scenes']} | {c['objects']} | {c['over_wall']} "
          f"({c['over_wall'] / c['objects']:.1%}) | {c['scenes_with_one_over']} "
          f"({c['scenes_with_one_over'] / c['scenes']:.1%}) | {c['targets_over_wall']} of "
          f"{c['targets']} | {c['removed_or_redropped']} | {c['seconds']} |")
    with open(args.json, "w") as fh:
        json.dump(c, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
