"""``sim-annotate``: real RGB-D frames annotated with object models, as a BOP dataset.

    sim-annotate --frames tests/data/real_frames --assets tests/data/ycb_sample/models \\
        --boxes tests/data/real_frames/boxes.json --out data/real_bop

The only manual input is a rough box per object and frame (--boxes, a JSON file
{"000001": {"drill": [x0, y0, x1, y1], ...}}). Each object's pose is searched by many-start ICP
against the real depth in its box and ranked by rendering the model (sim/label/fit.py); the
masks and scene_gt_info are BOP's visibility test against the real depth
(sim/label/visibility.py). A fit whose median depth residual exceeds 5 mm is warned about.
Writes OUT in BOP's layout, with annotation.json (residuals, uniqueness, support planes) and
overlays/ (docs/format.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from sim.assets import AssetError, load_catalog
from sim.core.errors import fail
from sim.label.annotate import GOOD_FIT, label_frames, resolve_boxes
from sim.label.bop_dataset import check_out, image_id, write_bop_dataset
from sim.label.frames import CameraFile, LabelError, read_boxes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sim-annotate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=Path, required=True, metavar="DIR",
                        help="NNNNNN-color.png and NNNNNN-depth.png files")
    parser.add_argument("--camera", type=Path, metavar="JSON",
                        help="BOP camera.json of the frames (default DIR/camera.json)")
    parser.add_argument("--assets", metavar="MODELS",
                        help="YCB-Video or BOP models folder (default: the built-ins)")
    parser.add_argument("--objects", metavar="NAMES",
                        help="annotate only these objects, comma-separated (default: all boxed)")
    parser.add_argument("--boxes", type=Path, required=True, metavar="JSON",
                        help='rough boxes: {"000001": {"drill": [x0, y0, x1, y1]}}')
    parser.add_argument("--out", type=Path, required=True, metavar="BOP_DIR")
    parser.add_argument("--starts", type=int, default=200,
                        help="ICP starts per object (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        if args.starts < 1:
            raise LabelError(f"--starts: expected a positive count, got {args.starts}")
        check_out(args.out)
        camera = CameraFile.read(args.camera or args.frames / "camera.json")
        catalog = load_catalog(args.assets)
        objects = None if args.objects is None else tuple(
            n for n in args.objects.split(",") if n)
        boxes = resolve_boxes(read_boxes(args.boxes, camera.intrinsics), catalog, objects)
        for frame_id in boxes:
            image_id(frame_id)
        total = sum(len(named) for named in boxes.values())
        with tqdm(total=total, desc="sim-annotate", unit="object") as bar:
            labelled = list(label_frames(args.frames, camera, boxes, catalog, args.starts,
                                         args.seed, lambda: bar.update(1)))
        write_bop_dataset(args.out, labelled, {
            "frames": str(args.frames), "boxes": str(args.boxes), "assets": args.assets,
            "starts": args.starts, "seed": args.seed})
    except (LabelError, AssetError) as exc:
        return fail("sim-annotate", exc)
    print(f"{'frame':<8}{'object':<22}{'residual mm':>12}{'ambiguity':>10}{'visib_fract':>12}")
    for item in labelled:
        for i in item.instances:
            print(f"{i.frame_id:<8}{i.asset.name:<22}{i.residual * 1000:>12.2f}"
                  f"{i.fit.ambiguity_ratio:>10.2f}{i.info.visib_fract:>12.3f}")
            if not i.good:
                print(f"sim-annotate: warning: frame {i.frame_id} {i.asset.name}: median depth "
                      f"residual {i.residual * 1000:.1f} mm exceeds {GOOD_FIT * 1000:.0f} mm",
                      file=sys.stderr)
    print(f"sim-annotate: wrote {len(labelled)} frames to {args.out} (BOP layout, split test)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
