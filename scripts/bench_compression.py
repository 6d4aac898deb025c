"""Benchmark image codecs of the shards: encode and decode ms per frame, bytes per frame.

Renders --frames real frames (10-object scenes, 640x480: rgb, depth, instance, the generator's
path) and writes them, one frame per chunk as the shards do, into an HDF5 file on disk with each
codec, then reads them back. Codecs: no compression, gzip levels with and without the shuffle
filter, lzf (built into h5py), and zstd, lz4 and blosc through hdf5plugin when it is installed.
The ``*`` rows are the codecs ``--compression`` offers, written as the shard writer writes them
(sim/dataset/shards.py ``write_image``: gzip's chunks deflated by ISA-L); the other rows through
h5py and HDF5's own filters (zlib for gzip). Prints a table, writes JSON (--json).

    .venv/bin/python scripts/bench_compression.py [--frames 20] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("LP_NUM_THREADS", "1")

import h5py  # noqa: E402
import numpy as np  # noqa: E402

from sim.dataset.shards import (  # noqa: E402
    IMAGE_CODECS,
    chunk_encoder,
    image_compression,
    write_image,
)

MODALITIES = ("rgb", "depth", "instance")


def render_frames(frames: int, views_per_scene: int = 5, seed: int = 0) -> list[dict]:
    """``frames`` dicts of rgb (H, W, 3) uint8, depth (H, W) uint16, instance (H, W) uint8."""
    from sim.annotate.views import SceneViews
    from sim.assets import load_catalog
    from sim.core.camera import Intrinsics, ViewSampler
    from sim.render.renderer import Renderer
    from sim.scene.clutter import SceneConfig, build_scene
    from sim.scene.physics import Physics

    catalog = load_catalog()
    rng = np.random.default_rng(seed)
    sampler = ViewSampler()
    out = []
    with Renderer(Intrinsics.ycbv()) as renderer, Physics() as physics:
        views = SceneViews(renderer)
        for f in range(frames):
            if f % views_per_scene == 0:
                views.load(build_scene(catalog, SceneConfig(distractors=(9, 9)), rng, physics))
            view = views.render(sampler.sample(rng, views.scene.target_centre))
            out.append({"rgb": view.rgb, "depth": view.depth, "instance": view.instance})
    return out


def candidates() -> dict[str, dict]:
    """Codec name -> h5py create_dataset keyword arguments (those that can run here)."""
    table: dict[str, dict] = {"none": {}}
    for level in (1, 3, 6):
        table[f"gzip {level}"] = {"compression": "gzip", "compression_opts": level}
        table[f"gzip {level} + shuffle"] = {**table[f"gzip {level}"], "shuffle": True}
    table["lzf"] = {"compression": "lzf"}
    table["lzf + shuffle"] = {"compression": "lzf", "shuffle": True}
    try:
        import hdf5plugin
    except ImportError:
        print("hdf5plugin not installed: zstd, lz4 and blosc rows left out")
        hdf5plugin = None
    if hdf5plugin is not None:
        for level in (1, 3):
            table[f"zstd {level} + shuffle"] = {**hdf5plugin.Zstd(clevel=level), "shuffle": True}
        table["lz4 + shuffle"] = {**hdf5plugin.LZ4(), "shuffle": True}
        for cname in ("lz4", "zstd"):
            table[f"blosc {cname} 1 (byte shuffle)"] = dict(hdf5plugin.Blosc(
                cname=cname, clevel=1, shuffle=hdf5plugin.Blosc.SHUFFLE))
    for codec in IMAGE_CODECS:  # the options of --compression, as the shards write them
        try:
            table[f"* --compression {codec}"] = image_compression(codec)
        except ImportError:
            pass
    return table


def measure_once(frames: list[dict], kwargs: dict, path: Path, writer: bool = False) -> dict:
    """Write the frames with one codec (``writer``: as the shard writer does, else through
    h5py) and read them back: seconds and bytes per frame."""
    n = len(frames)
    start = time.perf_counter()
    with h5py.File(path, "w") as h5:
        sets = {m: h5.create_dataset(m, (n, *frames[0][m].shape), frames[0][m].dtype,
                                     chunks=(1, *frames[0][m].shape), **kwargs)
                for m in MODALITIES}
        encoders = {m: chunk_encoder(d) if writer else None for m, d in sets.items()}
        for i, frame in enumerate(frames):
            for m in MODALITIES:
                write_image(sets[m], i, frame[m], encoders[m])
    encode = time.perf_counter() - start
    start = time.perf_counter()
    with h5py.File(path, "r") as h5:
        for i in range(n):
            back = {m: h5[m][i] for m in MODALITIES}
        sizes = {m: h5[m].id.get_storage_size() / n for m in MODALITIES}
    decode = time.perf_counter() - start
    for m in MODALITIES:  # lossless: the last frame comes back as written
        if not np.array_equal(back[m], frames[-1][m]):
            raise RuntimeError(f"{kwargs}: {m} does not decode to what was written")
    path.unlink()
    return {"encode_ms": 1000 * encode / n, "decode_ms": 1000 * decode / n,
            "bytes_per_frame": sum(sizes.values()), "bytes_per_modality": sizes}


def measure(frames: list[dict], codecs: dict[str, dict], folder: Path, repeat: int) -> dict:
    """Per codec, the best of ``repeat`` rounds; each round runs every codec once, in turn,
    so that a busy machine slows all of them alike."""
    best: dict[str, dict] = {}
    for _ in range(repeat):
        for name, kwargs in codecs.items():
            r = measure_once(frames, kwargs, folder / "bench.h5", name.startswith("*"))
            if name in best:
                r["encode_ms"] = min(r["encode_ms"], best[name]["encode_ms"])
                r["decode_ms"] = min(r["decode_ms"], best[name]["decode_ms"])
            best[name] = r
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", default="bench_compression.json")
    args = parser.parse_args()
    frames = render_frames(args.frames)
    with tempfile.TemporaryDirectory(prefix="rotsim-codec-") as tmp:
        results = measure(frames, candidates(), Path(tmp), args.repeat)
    print(f"{args.frames} frames, best of {args.repeat} rounds, load average "
          f"{os.getloadavg()[0]:.1f}; raw frame "
          f"{sum(frames[0][m].nbytes for m in MODALITIES) / 1e3:.0f} KB")
    print("| codec | encode ms/frame | decode ms/frame | KB/frame | rgb | depth | instance |")
    print("|---|---|---|---|---|---|---|")
    for name, r in results.items():
        per = r["bytes_per_modality"]
        print(f"| {name} | {r['encode_ms']:.1f} | {r['decode_ms']:.1f} | "
              f"{r['bytes_per_frame'] / 1e3:.0f} | "
              + " | ".join(f"{per[m] / 1e3:.0f}" for m in MODALITIES) + " |")
    with open(args.json, "w") as fh:
        json.dump({"frames": args.frames, "repeat": args.repeat, "codecs": results}, fh,
                  indent=1)


if __name__ == "__main__":
    main()
