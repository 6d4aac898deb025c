"""Demo: settle one cluttered scene, render a few views, write a contact sheet and a table.

    .venv/bin/python scripts/demo_scene.py --out demo_out [--views 3] [--seed 0]

Rows of the sheet: RGB, instance image (the target outlined: full silhouette in red, visible
part in green), depth. The table lists every instance of the first view with its occlusion.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from sim.assets import load_catalog
from sim.camera import Intrinsics, ViewSampler
from sim.render import Renderer
from sim.scene import SceneConfig, build_scene
from sim.views import SceneViews


def target_overlay(view, renderer: Renderer, node) -> np.ndarray:
    """Instance image in grey, the target's full silhouette in red and its visible part green."""
    grey = ((view.instance.astype(int) * 37) % 200 + 30).astype(np.uint8)
    grey[view.instance == 0] = 0
    img = np.repeat(grey[..., None], 3, axis=2)
    full = renderer.silhouettes(view.T_world_cam, [node]) & 1
    img[full > 0] = (220, 40, 40)
    img[view.instance == 1] = (40, 200, 40)
    return img


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="demo_out")
    parser.add_argument("--views", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    catalog = load_catalog()
    scene = build_scene(catalog, SceneConfig(targets=("drill",), distractors=(6, 9)), rng)
    sampler = ViewSampler()
    with Renderer(Intrinsics.ycbv()) as renderer:
        views = SceneViews(renderer)
        views.load(scene)
        rendered = [views.render(sampler.sample(rng, scene.target_centre))
                    for _ in range(args.views)]
        overlays = [target_overlay(v, renderer, views._nodes[0]) for v in rendered]
    depth = [cv2.applyColorMap(cv2.convertScaleAbs(v.depth, alpha=255 / max(1, v.depth.max())),
                               cv2.COLORMAP_VIRIDIS)[..., ::-1] for v in rendered]
    sheet = np.concatenate([np.concatenate([v.rgb for v in rendered], axis=1),
                            np.concatenate(overlays, axis=1), np.concatenate(depth, axis=1)])
    cv2.imwrite(str(out / "scene_views.png"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    t = rendered[0].instances
    rows = ["| row | object | target | visible px | full px | O | O (trunc) |",
            "|---|---|---|---|---|---|---|"]
    for i, a in enumerate(scene.objects):
        rows.append(f"| {i + 1} | {a.name} | {'yes' if t['is_target'][i] else ''} | "
                    f"{t['visible_px'][i]} | {t['full_px'][i]} | {t['occlusion'][i]:.3f} | "
                    f"{t['occlusion_trunc'][i]:.3f} |")
    (out / "scene_view0.md").write_text("\n".join(rows) + "\n")
    print("\n".join(rows))
    print(f"demo: {scene.kind} scene with {len(scene.objects)} objects settled in "
          f"{scene.settle_steps} steps; views in {out / 'scene_views.png'}")


if __name__ == "__main__":
    main()
