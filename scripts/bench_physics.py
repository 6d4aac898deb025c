"""Benchmark physics settling: ms per 10-object scene, steps, objects kept, deepest contact.

Deepest contact: the deepest interpenetration of a dynamic body with any other body or the
support at the end of a scene, from pybullet's closest points.

bench_render's scene (one target, nine distractors, random support), with the catalogue warm
and one scene settled before timing. ``--against DIR`` measures another checkout of rotsim in
the same run (its ``sim`` imported from DIR, e.g. ``git worktree add /tmp/old main``), the two
alternating ``--rounds`` times, so that a busy machine slows both alike. Prints a table and
writes JSON (--json).

    .venv/bin/python scripts/bench_physics.py [--scenes 10] [--against /tmp/old]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def measure(scenes: int, seed: int) -> dict:
    """Settle ``scenes`` scenes with the ``sim`` on sys.path; their costs and outcomes."""
    import pybullet as pb

    from sim.assets import load_catalog
    from sim.scene.clutter import SceneConfig, build_scene
    from sim.scene.physics import Physics

    catalog = load_catalog()
    list(catalog)
    config = SceneConfig(distractors=(9, 9))
    rng = np.random.default_rng(seed)
    seconds, steps, kept, deepest = [], [], [], []
    with Physics() as physics:
        build_scene(catalog, config, rng, physics)
        for _ in range(scenes):
            start = time.perf_counter()
            scene = build_scene(catalog, config, rng, physics)
            seconds.append(time.perf_counter() - start)
            steps.append(scene.settle_steps)
            kept.append(len(scene.objects))
            bodies = [pb.getBodyUniqueId(i, physicsClientId=physics.client)
                      for i in range(pb.getNumBodies(physicsClientId=physics.client))]
            dynamic = {b for b in bodies
                       if pb.getDynamicsInfo(b, -1, physicsClientId=physics.client)[0] > 0}
            deepest.append(max([0.0] + [-p[8] for a in dynamic for b in bodies if a != b
                                        for p in pb.getClosestPoints(
                                            a, b, 0.0, physicsClientId=physics.client)]))
    return {"sim": os.path.dirname(sys.modules["sim"].__file__),
            "ms_per_scene": 1000 * float(np.mean(seconds)),
            "median_ms": 1000 * float(np.median(seconds)), "steps": float(np.mean(steps)),
            "objects_kept": float(np.mean(kept)), "deepest_contact_mm": 1000 * max(deepest)}


def measure_in(tree: str | None, scenes: int, seed: int) -> dict:
    """``measure`` in a fresh interpreter whose ``sim`` comes from the checkout ``tree`` (None:
    this one), this script's own code measuring."""
    root = os.path.abspath(tree) if tree else os.path.dirname(os.path.dirname(__file__))
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([sys.executable, os.path.abspath(__file__), "--scenes", str(scenes),
                        "--seed", str(seed), "--measure-only", out.name], check=True, cwd=root,
                       env={**os.environ, "PYTHONPATH": root})
        return json.load(open(out.name))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--against", help="another rotsim checkout, measured alternately")
    parser.add_argument("--json", default="bench_physics.json")
    parser.add_argument("--measure-only", metavar="OUT", help=argparse.SUPPRESS)  # one round
    args = parser.parse_args()
    if args.measure_only:  # a round in a fresh interpreter, with the sim of PYTHONPATH
        with open(args.measure_only, "w") as fh:
            json.dump(measure(args.scenes, args.seed), fh)
        return
    if args.against and not os.path.isdir(os.path.join(args.against, "sim")):
        parser.error(f"--against {args.against}: expected a rotsim checkout (with sim/)")
    load = os.getloadavg()[0]
    runs: dict[str, list[dict]] = {"this": [], "against": []}
    for _ in range(args.rounds):
        for name, tree in (("this", None), ("against", args.against)):
            if name == "this" or tree:
                runs[name].append(measure_in(tree, args.scenes, args.seed))
    print(f"{args.scenes} scenes x {args.rounds} rounds, load average {load:.1f} at the start")
    print("| sim | ms per scene (mean, per round) | steps | objects kept | deepest contact |")
    print("|---|---|---|---|---|")
    for rows in runs.values():
        if rows:
            ms = " / ".join(f"{r['ms_per_scene']:.0f}" for r in rows)
            r = rows[0]
            print(f"| {r['sim']} | {ms} | {r['steps']:.0f} | {r['objects_kept']:.1f} | "
                  f"{r['deepest_contact_mm']:.1f} mm |")
    if runs["against"]:
        ratio = (np.mean([r["ms_per_scene"] for r in runs["against"]])
                 / np.mean([r["ms_per_scene"] for r in runs["this"]]))
        print(f"\nthis checkout settles {ratio:.2f}x as fast as {args.against}")
    with open(args.json, "w") as fh:
        json.dump({"load_average": load, **runs}, fh, indent=1)


if __name__ == "__main__":
    main()
