"""Bytes per exported frame: the YCB-Video and BOP exports of one dataset, and the amodal
modality inside its shards.

Generates --frames drill frames with every modality (amodal included) in a temporary folder,
or measures an existing DATASET, exports it both ways, and prints a table of bytes per frame by
file kind (models/, written once per export, apart). Writes JSON (--json).

    .venv/bin/python scripts/measure_formats.py [--frames 40] [--workers 2] [--dataset DIR]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections import defaultdict
from pathlib import Path

import h5py

from sim.formats.bop_writer import export_bop
from sim.formats.ycbv_writer import export_ycbv
from sim.generate.config import GenerateConfig
from sim.generate.driver import run


def kind_of(path: Path, root: Path) -> str:
    """A file's kind: models, a BOP folder (rgb, depth, mask, ...), json, or a YCB-Video
    suffix (-color.png, -meta.mat, ...)."""
    rel = path.relative_to(root)
    if rel.parts[0] == "models":
        return "models (once)"
    if rel.parts[0] == "image_sets":
        return "lists"
    if path.suffix == ".json":
        return "json"
    if rel.parts[0] == "data":
        return path.name[path.name.index("-"):]
    return rel.parts[-2]


def sizes(root: Path) -> dict[str, int]:
    out: dict[str, int] = defaultdict(int)
    for p in root.rglob("*"):
        if p.is_file():
            out[kind_of(p, root)] += p.stat().st_size
    return dict(out)


def amodal_bytes(dataset: Path) -> tuple[int, int]:
    """(stored bytes of the amodal datasets, stored bytes of the whole shards)."""
    amodal = total = 0
    for path in sorted(dataset.glob("shard-*.h5")):
        total += path.stat().st_size
        with h5py.File(path, "r") as h5:
            for name in ("amodal_rle", "amodal_offsets"):
                if name in h5["instances"]:
                    amodal += h5["instances"][name].id.get_storage_size()
    return amodal, total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--dataset", type=Path, help="measure this dataset instead")
    parser.add_argument("--json", type=Path, default=Path("measure_formats.json"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        dataset = args.dataset
        if dataset is None:
            dataset = tmp / "ds"
            run(GenerateConfig(objects=("035_power_drill",), frames=args.frames,
                               out=str(dataset), workers=args.workers,
                               frames_per_shard=-(-args.frames // args.workers),
                               modalities=("rgb", "depth", "instance", "points", "amodal")),
                ["measure_formats"])
        frames = json.loads((dataset / "manifest.json").read_text())["frames"]
        export_ycbv(dataset, tmp / "ycbv")
        export_bop(dataset, tmp / "bop")
        amodal, shards = amodal_bytes(dataset)
        result = {"frames": frames, "ycbv": sizes(tmp / "ycbv"), "bop": sizes(tmp / "bop"),
                  "shard": {"amodal": amodal, "all": shards}}
    print("| format | file kind | bytes per frame |\n|---|---|---|")
    for fmt in ("ycbv", "bop", "shard"):
        parts = result[fmt]
        per_frame = sum(v for k, v in parts.items() if k not in ("models (once)", "all"))
        for kind, n in sorted(parts.items()):
            shown = f"{n / 1e6:.1f} MB in all" if kind == "models (once)" else f"{n / frames:,.0f}"
            print(f"| {fmt} | {kind} | {shown} |")
        if fmt != "shard":
            print(f"| {fmt} | **per frame, all files** | **{per_frame / frames:,.0f}** |")
    args.json.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
