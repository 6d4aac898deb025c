"""On which of its resting poses do our settled scenes leave each object? ``build_scene`` over
many seeds (no rendering), the target cycling through the studied objects; every settled
instance is classified by the stable pose (trimesh, from the built-in mesh, every pose kept)
whose down direction, in the object frame, is nearest the world's down (the support's floor
is horizontal, its normal +z, on a table and in a bin alike), and grouped as on its base (the
pose nearest the object's -z: the built-ins are built z up), on its top (the pose nearest +z,
when one is within 30 degrees of it) or on a side (the rest). An instance tilted more than
15 degrees from its nearest pose leans (on another object or a wall). Prints a Markdown table
against trimesh's quasi-static probabilities and writes JSON.

    .venv/bin/python -m studies.13_resting_poses.resting_poses --scenes 800 --json drop.json
    .venv/bin/python -m studies.13_resting_poses.resting_poses --scenes 800 \\
        --placement upright --json upright.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

#: the objects the study reports (aliases or full names), cycled as the scenes' target
OBJECTS = ("mustard", "cracker_box", "sugar_box", "soup_can", "master_chef_can", "bleach",
           "pitcher", "drill", "mug", "banana")
TOP_DEGREES = 30.0  # a pose is the object's top when its down is this near the object's +z
LEAN_DEGREES = 15.0  # an instance this far from its nearest stable pose leans
GROUPS = ("base", "top", "side")


@dataclass(frozen=True)
class PoseTable:
    """An object's stable poses: (S, 3) unit down directions (object frame), (S,) trimesh's
    quasi-static probabilities, and (S,) the group of each ("base", "top" or "side")."""

    downs: np.ndarray
    probs: np.ndarray
    groups: tuple[str, ...]

    def classify(self, R: np.ndarray) -> tuple[int, float]:
        """The nearest stable pose of an object at (3, 3) object-to-world rotation R, and the
        angle (degrees) between its down and the world's down."""
        down = R.T @ np.array([0.0, 0.0, -1.0])
        cos = self.downs @ down
        k = int(np.argmax(cos))
        return k, float(np.degrees(np.arccos(np.clip(cos[k], -1.0, 1.0))))

    def group_probs(self) -> dict[str, float]:
        return {g: float(sum(p for p, h in zip(self.probs, self.groups) if h == g))
                for g in GROUPS}


def pose_table(asset) -> PoseTable:
    """The PoseTable of an asset, from every stable pose trimesh finds on its mesh."""
    from sim.assets.extent import down_directions, resting_poses

    poses, probs = resting_poses(asset, threshold=0.0)
    downs = down_directions(poses)
    base = int(np.argmax(-downs[:, 2]))
    top = int(np.argmax(downs[:, 2]))
    is_top = downs[top, 2] >= np.cos(np.radians(TOP_DEGREES)) and top != base
    groups = tuple("base" if k == base else "top" if is_top and k == top else "side"
                   for k in range(len(downs)))
    return PoseTable(downs, probs, groups)


def measure(scenes: int, seed: int, placement: str) -> dict:
    from sim.assets import load_catalog
    from sim.scene.clutter import SceneConfig, build_scene
    from sim.scene.physics import Physics

    catalog = load_catalog()
    names = [catalog.resolve(o) for o in OBJECTS]
    tables = {n: pose_table(catalog.get(n)) for n in catalog.names}
    counts = {n: {"instances": 0, "leaning": 0, "poses": [0] * len(t.groups),
                  "base_by_support": {"table": [0, 0], "bin": [0, 0]}}
              for n, t in tables.items()}
    start = time.perf_counter()
    with Physics() as physics:
        for k in tqdm(range(scenes), desc=f"{placement} scenes", unit="scene"):
            config = SceneConfig(targets=(names[k % len(names)],), placement=placement)
            scene = build_scene(catalog, config, np.random.default_rng([seed, k]), physics)
            for asset, T in zip(scene.objects, scene.poses):
                table, c = tables[asset.name], counts[asset.name]
                pose, tilt = table.classify(T[:3, :3])
                c["instances"] += 1
                c["poses"][pose] += 1
                c["leaning"] += int(tilt > LEAN_DEGREES)
                c["base_by_support"][scene.kind][0] += int(table.groups[pose] == "base")
                c["base_by_support"][scene.kind][1] += 1
    out = {"scenes": scenes, "seed": seed, "placement": placement,
           "seconds": round(time.perf_counter() - start, 1), "objects": {}}
    for n, t in tables.items():
        c = counts[n]
        shares = {g: sum(m for m, h in zip(c["poses"], t.groups) if h == g)
                  / max(c["instances"], 1) for g in GROUPS}
        out["objects"][n] = {**c, "shares": shares, "trimesh": t.group_probs(),
                             "downs": np.round(t.downs, 3).tolist(),
                             "probs": np.round(t.probs, 4).tolist(), "groups": t.groups,
                             "studied": n in names}
    return out


def markdown(result: dict) -> str:
    """The table of the studied objects: instances, shares on base / top / side (trimesh's
    probabilities beside them), and the share leaning."""
    lines = ["| object | instances | on its base | on its top | on a side | leaning "
             "(> 15 deg) | trimesh base / top / side |", "|---|---|---|---|---|---|---|"]
    for n, o in result["objects"].items():
        if not o["studied"]:
            continue
        s, t = o["shares"], o["trimesh"]
        lines.append(f"| {n} | {o['instances']} | {s['base']:.0%} | {s['top']:.0%} | "
                     f"{s['side']:.0%} | {o['leaning'] / max(o['instances'], 1):.0%} | "
                     f"{t['base']:.0%} / {t['top']:.0%} / {t['side']:.0%} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", type=int, default=800)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--placement", choices=["drop", "upright"], default="drop")
    p.add_argument("--json", default="resting_poses.json")
    args = p.parse_args(argv)
    if args.scenes < 1:
        print(f"resting_poses: --scenes {args.scenes}: expected >= 1", file=sys.stderr)
        return 2
    result = measure(args.scenes, args.seed, args.placement)
    print(f"placement {args.placement}, {args.scenes} scenes, seed {args.seed}, "
          f"{result['seconds']} s")
    print(markdown(result))
    with open(args.json, "w") as fh:
        json.dump(result, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
