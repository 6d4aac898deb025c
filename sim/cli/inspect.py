"""``sim-inspect DIR``: counts, class and occlusion histograms, shard integrity, contact sheet.

Writes DIR/inspect/ (or --out): report.md, histograms.png, contact_sheet.png. Exits 1 when a
shard is damaged (each is named with the reason).

``sim-inspect SWEEP`` (a sim-sweep folder): achieved occlusion per level, sweep.png and
sweep.md in SWEEP/inspect/.

``sim-inspect --ycbv ROOT [--list keyframe] [DIR]``: per-object occlusion histograms of the real
YCB-Video frames (O by rendering, cached), beside those of the synthetic dataset DIR if given:
ycbv_occlusion.png and ycbv_occlusion.md. One rule on both sides: instances with no visible
pixel have no O (counted under "no pixels"); O is clipped to [0, 1] (the count is shown).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.core.errors import fail
from sim.dataset.inspect import (
    compare_occlusion,
    contact_sheet,
    inspect_dataset,
    per_class_occlusion,
    plot_histograms,
    plot_sweep,
    synthetic_class_occlusion,
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sim-inspect", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dataset", type=Path, metavar="DIR", nargs="?")
    parser.add_argument("--out", type=Path, help="folder for the report (default DIR/inspect)")
    parser.add_argument("--frames", type=int, default=4, help="frames on the contact sheet")
    parser.add_argument("--ycbv", type=Path, metavar="ROOT", help="a YCB-Video root")
    parser.add_argument("--list", default="keyframe", help="YCB-Video frame list (keyframe)")
    args = parser.parse_args(argv)
    if args.dataset is None and args.ycbv is None:
        parser.error("give a dataset folder DIR, --ycbv ROOT, or both")
    if args.dataset is not None and (args.dataset / "sweep.json").exists():
        return inspect_sweep(args.dataset, args.out or args.dataset / "inspect")
    if args.dataset is not None and not (args.dataset / "manifest.json").exists():
        print(f"sim-inspect: error: {args.dataset}: no manifest.json (not a sim-generate "
              "dataset)", file=sys.stderr)
        return 2
    out = args.out or (args.dataset / "inspect" if args.dataset else Path("ycbv_inspect"))
    out.mkdir(parents=True, exist_ok=True)
    if args.ycbv is not None:
        return inspect_ycbv(args.ycbv, args.list, args.dataset, out)
    report = inspect_dataset(args.dataset)
    text = report.markdown()
    (out / "report.md").write_text(text + "\n")
    print(text)
    if report.shards:
        plot_histograms(report, out / "histograms.png")
        contact_sheet(args.dataset, out / "contact_sheet.png", args.frames)
        print(f"\nwrote {out / 'report.md'}, {out / 'histograms.png'}, "
              f"{out / 'contact_sheet.png'}")
    for name, reason in report.damaged.items():
        print(f"sim-inspect: damaged shard {args.dataset / name}: {reason}", file=sys.stderr)
    return 1 if report.damaged else 0


def inspect_ycbv(root: Path, list_name: str, synthetic: Path | None, out: Path) -> int:
    from sim.assets import AssetError
    from sim.formats.ycbv_occlusion import occlusion_table
    from sim.formats.ycbv_reader import YCBVError, YCBVideo

    try:
        data = YCBVideo(root)
        ids = data.frame_list(list_name)
        data.check_frames(ids)
        real = per_class_occlusion(occlusion_table(data, ids))
    except (YCBVError, AssetError) as exc:
        return fail("sim-inspect", exc)
    names = {c: data.model_name(c) for c in real}
    synth = synthetic_class_occlusion(synthetic) if synthetic is not None else None
    names.update({c: data.model_name(c) for c in synth or {}})
    table = compare_occlusion(real, synth, names, out / "ycbv_occlusion.png")
    (out / "ycbv_occlusion.md").write_text(table + "\n")
    print(table)
    print(f"\nwrote {out / 'ycbv_occlusion.png'}, {out / 'ycbv_occlusion.md'}")
    return 0


def inspect_sweep(root: Path, out: Path) -> int:
    from sim.dataset.sweep_file import achieved, read_sweep, sweep_table

    sweep = read_sweep(root)
    for e in sweep["levels"]:
        e["achieved"] = achieved(root / e["dir"], e["level"], sweep["tolerance"])
    out.mkdir(parents=True, exist_ok=True)
    table = sweep_table(sweep)
    (out / "sweep.md").write_text(table + "\n")
    plot_sweep(root, sweep, out / "sweep.png")
    print(table)
    print(f"\nwrote {out / 'sweep.md'}, {out / 'sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
