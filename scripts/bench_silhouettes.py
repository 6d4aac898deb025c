"""Silhouettes against the instance pass, ms per view, for this tree and a baseline tree.

The bench_render scene (ten objects: one target, nine distractors, 640x480, llvmpipe on one
thread): per view, the instance pass (instance image and depth in one pass) and all
silhouettes (``count_silhouettes``: the OR pass plus the border tiles of instances that reach
past the image), as ``SceneViews.render`` times them (in CPU time unless --clock wall). With
``--baseline DIR`` (a checkout of an earlier revision, e.g. the main branch) the same views
are measured with that tree's ``sim`` in a subprocess, so before and after come from one run,
and their pixel counts are compared. The baseline must have the staged layout
(``sim/annotate/``: 2026-12-16 on), since this script's measuring function imports from it.
Prints a table and writes JSON (--json).

    .venv/bin/python scripts/bench_silhouettes.py [--views 100] [--baseline /work/main]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

os.environ["LP_NUM_THREADS"] = "1"

import numpy as np  # noqa: E402

STAGES = ("instances+depth", "silhouettes")


def measure(views: int, views_per_scene: int, seed: int, clock: str) -> dict:
    """ms per view of each stage in STAGES, the instances reaching past the image per view,
    and the silhouette pixel counts (for comparing trees), with the ``sim`` on sys.path.
    ``clock``: "cpu" (this process's CPU time, all its threads, llvmpipe's included) or
    "wall"."""
    import sim
    import sim.annotate.views
    from sim.annotate.views import Appearance, SceneViews
    from sim.assets import load_catalog
    from sim.core.camera import Intrinsics, ViewSampler
    from sim.render.renderer import Renderer
    from sim.scene.clutter import SceneConfig, build_scene
    from sim.scene.physics import Physics

    if clock == "cpu":  # SceneViews times its stages with time.perf_counter
        sim.annotate.views.time = types.SimpleNamespace(perf_counter=time.process_time)
    catalog = load_catalog()
    config = SceneConfig(distractors=(9, 9))
    rng = np.random.default_rng(seed)
    sampler = ViewSampler()
    full, trunc, truncated = [], [], 0
    with Renderer(Intrinsics.ycbv()) as renderer, Physics() as physics:
        scene_views = SceneViews(renderer, Appearance(rgb=False))
        for v in range(views):
            if v % views_per_scene == 0:
                scene_views.load(build_scene(catalog, config, rng, physics))
            view = scene_views.render(sampler.sample(rng, scene_views.scene.target_centre))
            full += view.instances["full_px"].tolist()
            trunc += view.instances["full_px_trunc"].tolist()
            truncated += int(np.count_nonzero(view.instances["full_px_trunc"]
                                              > view.instances["full_px"]))
    return {"sim": str(Path(sim.__file__).parent),
            "ms_per_view": {s: 1000 * scene_views.timings[s] / views for s in STAGES},
            "truncated_per_view": truncated / views, "full_px": full, "full_px_trunc": trunc}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", type=int, default=100)
    parser.add_argument("--views-per-scene", type=int, default=25)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--baseline", metavar="DIR",
                        help="a checkout of an earlier revision, measured in the same run")
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                        help="cpu (default): CPU time of the measuring process, which other "
                        "processes on a shared machine disturb less than wall time")
    parser.add_argument("--json", default="bench_silhouettes.json")
    parser.add_argument("--measure-only", metavar="OUT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure_only:  # the views in a fresh interpreter, with the sim of PYTHONPATH
        with open(args.measure_only, "w") as fh:
            json.dump(measure(args.views, args.views_per_scene, args.seed, args.clock), fh)
        return
    if args.baseline and not (Path(args.baseline) / "sim" / "annotate" / "occlusion.py").is_file():
        parser.error(f"--baseline {args.baseline}: expected a rotsim checkout with the staged "
                     "layout (sim/annotate/occlusion.py)")

    runs = {"this tree": measure(args.views, args.views_per_scene, args.seed, args.clock)}
    if args.baseline:
        root = os.path.abspath(args.baseline)
        with tempfile.NamedTemporaryFile(suffix=".json") as out:  # the baseline's sim, this code
            subprocess.run([sys.executable, os.path.abspath(__file__), *sys.argv[1:],
                            "--measure-only", out.name], check=True, cwd=root,
                           env={**os.environ, "PYTHONPATH": root})
            runs = {"baseline": json.load(open(out.name)), **runs}
    print(f"{args.views} views, {args.clock} time")
    print("| tree | instance pass (ms/view) | silhouettes (ms/view) | silhouettes / instance "
          "pass | instances past the border per view |\n|---|---|---|---|---|")
    for name, r in runs.items():
        ms = r["ms_per_view"]
        r["ratio"] = ms["silhouettes"] / ms["instances+depth"]
        print(f"| {name} ({r['sim']}) | {ms['instances+depth']:.1f} | {ms['silhouettes']:.1f} | "
              f"{r['ratio']:.2f} | {r['truncated_per_view']:.1f} |")
    result = {"views": args.views, "views_per_scene": args.views_per_scene, "seed": args.seed,
              "clock": args.clock,
              "runs": {name: {k: v for k, v in r.items() if not k.startswith("full_px")}
                       for name, r in runs.items()}}
    if args.baseline:
        same = all(runs["baseline"][k] == runs["this tree"][k]
                   for k in ("full_px", "full_px_trunc"))
        result["counts_identical"] = same
        print(f"silhouette pixel counts (full_px, full_px_trunc) identical to the baseline's: "
              f"{'yes' if same else 'NO'}")
    with open(args.json, "w") as fh:
        json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
