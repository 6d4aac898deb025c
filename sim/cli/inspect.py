"""``sim-inspect DIR``: counts, class and occlusion histograms, shard integrity, contact sheet.

Writes DIR/inspect/ (or --out): report.md, histograms.png, contact_sheet.png. Exits 1 when a
shard is damaged (each is named with the reason).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.inspect import contact_sheet, inspect_dataset, plot_histograms


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sim-inspect", description=__doc__)
    parser.add_argument("dataset", type=Path, metavar="DIR")
    parser.add_argument("--out", type=Path, help="folder for the report (default DIR/inspect)")
    parser.add_argument("--frames", type=int, default=4, help="frames on the contact sheet")
    args = parser.parse_args(argv)
    if not (args.dataset / "manifest.json").exists():
        print(f"sim-inspect: error: {args.dataset}: no manifest.json (not a sim-generate "
              "dataset)", file=sys.stderr)
        return 2
    out = args.out or args.dataset / "inspect"
    out.mkdir(parents=True, exist_ok=True)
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


if __name__ == "__main__":
    sys.exit(main())
