"""Benchmark PN and DG training and inference on this CPU against the ceiling the same run
measures, and the data loader's rate on one core.

Ceiling = the machine's float32 matmul rate (FLOP/s, measured here) / the FLOPs per sample
(counted by torch's FlopCounterMode on one forward pass of the direct form; training is taken
as 3 forwards). The matmul rate is measured right before and right after each timing and
the two averaged, so each ratio is against the machine's speed of that moment (a shared
machine's speed moves by tens of percent within a run); the table shows it per row. Both
forms of each network are timed in the same run: ``direct`` (batch norm over every point and
edge, the test reference) and ``fused`` (learn/fused.py: max before batch norm, EdgeConv
statistics from per-point sums, the C kernels of learn/kernels.py; the form learn-train uses),
and the fused form with its per-point products in bfloat16 (``bf16``, learn/precision.py;
``--precision bf16``), with the same fields; its ratio is against the float32 ceiling, and
``speedup`` is its rate over the fused float32 rate of the same run.
The loader is timed alone, in this process, on one thread, on a small generated dataset
(or --data DIR).

    .venv/bin/python scripts/bench_train.py [--batch-size 128] [--points 256] [--data DIR]
        [--device cpu|cuda] [--steps 8] [--json bench_train.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from learn.data import SegmentOptions, ShardSegments
from learn.memory import keep_freed_memory
from learn.models import build_model
from learn.rotations import geodesic_distance, rotvec_to_rotmat


def synchronise(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def matmul_flops_per_s(device: torch.device, n: int = 2048, repeats: int = 20,
                       dtype: torch.dtype = torch.float32) -> float:
    a, b = (torch.randn(n, n, device=device).to(dtype) for _ in range(2))
    a @ b
    synchronise(device)
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    synchronise(device)
    return 2 * n**3 * repeats / (time.perf_counter() - start)


def beside_matmul(device: torch.device, timing, *args) -> tuple[float, float]:
    """(timing(*args), the matmul rate (FLOP/s) averaged from right before and right after
    it)."""
    before = matmul_flops_per_s(device, repeats=8)
    rate = timing(*args)
    return rate, (before + matmul_flops_per_s(device, repeats=8)) / 2


def forward_flops(model: torch.nn.Module, points: torch.Tensor) -> float:
    """FLOPs of one forward pass per sample."""
    model.eval()
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        model(points)
    return counter.get_total_flops() / len(points)


def train_rate(model, points, labels, steps: int) -> float:
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)

    def step():
        loss = geodesic_distance(model.to_rotmat(model(points)), rotvec_to_rotmat(labels)).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    step()
    synchronise(points.device)
    start = time.perf_counter()
    for _ in range(steps):
        step()
    synchronise(points.device)
    return steps * len(points) / (time.perf_counter() - start)


@torch.no_grad()
def infer_rate(model, points, steps: int) -> float:
    model.eval()
    model(points)
    synchronise(points.device)
    start = time.perf_counter()
    for _ in range(steps):
        model(points)
    synchronise(points.device)
    return steps * len(points) / (time.perf_counter() - start)


def loader_rate(data: Path, points: int, seconds: float = 5.0) -> float:
    """Segments per second read by one process on one thread (HDF5 read, sampling, label)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    ds = ShardSegments(data, "drill", SegmentOptions(points=points))
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        ds[(1, n % len(ds))]
        n += 1
    torch.set_num_threads(threads)
    return n / (time.perf_counter() - start)


def small_dataset(folder: Path) -> Path:
    from sim.cli.generate import main

    out = folder / "drill"
    main(["--objects", "drill", "--frames", "100", "--frames-per-shard", "50",
          "--views-per-scene", "25", "--out", str(out)])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--points", type=int, default=256)
    parser.add_argument("--steps", type=int, default=8, help="timed steps per measurement")
    parser.add_argument("--data", type=Path, help="a drill dataset for the loader timing")
    parser.add_argument("--device", default="cpu", help="cpu or cuda (scripts/device_check.sh)")
    parser.add_argument("--json", default="bench_train.json")
    args = parser.parse_args()
    keep_freed_memory()  # as learn-train does
    device = torch.device(args.device)
    torch.manual_seed(0)
    points = torch.randn(args.batch_size, args.points, 3, device=device) * 0.05
    labels = torch.randn(args.batch_size, 3, device=device)
    matmul = matmul_flops_per_s(device)
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu"
    results = {"device": name, "matmul_gflops": matmul / 1e9, "threads": torch.get_num_threads(),
               "batch_size": args.batch_size, "points": args.points, "models": {}}
    for arch in ("pn", "dg"):
        flops = forward_flops(build_model(arch, fused=False).to(device), points)
        for form in ("direct", "fused", "bf16"):
            model = build_model(arch, fused=form != "direct").to(device)
            model.set_precision("bf16" if form == "bf16" else "fp32")
            train, train_matmul = beside_matmul(device, train_rate, model, points, labels,
                                                args.steps)
            infer, infer_matmul = beside_matmul(device, infer_rate, model, points, args.steps)
            results["models"][f"{arch} {form}"] = {
                "gflop_per_sample": flops / 1e9,
                "train": train, "train_matmul_gflops": train_matmul / 1e9,
                "train_ceiling": train_matmul / (3 * flops),
                "infer": infer, "infer_matmul_gflops": infer_matmul / 1e9,
                "infer_ceiling": infer_matmul / flops,
            }
        fp32, bf16 = (results["models"][f"{arch} {f}"] for f in ("fused", "bf16"))
        bf16["speedup"] = {k: bf16[k] / fp32[k] for k in ("train", "infer")}
    with tempfile.TemporaryDirectory() as tmp:
        data = args.data or small_dataset(Path(tmp))
        results["loader_one_core"] = loader_rate(data, args.points)

    print(f"{name}: matmul {matmul / 1e9:.0f} GFLOP/s ({results['threads']} CPU threads); batch "
          f"{args.batch_size}, {args.points} points\n")
    print("| model | GFLOP/sample | train /s | matmul GFLOP/s | ceiling | ratio | infer /s | "
          "matmul GFLOP/s | ceiling | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for arch, r in results["models"].items():
        print(f"| {arch} | {r['gflop_per_sample']:.3f} | {r['train']:.0f} | "
              f"{r['train_matmul_gflops']:.0f} | {r['train_ceiling']:.0f} | "
              f"{r['train'] / r['train_ceiling']:.2f} | {r['infer']:.0f} | "
              f"{r['infer_matmul_gflops']:.0f} | {r['infer_ceiling']:.0f} | "
              f"{r['infer'] / r['infer_ceiling']:.2f} |")
    for arch in ("pn", "dg"):
        up = results["models"][f"{arch} bf16"]["speedup"]
        print(f"{arch} bf16 over fused float32: train {up['train']:.2f}x, infer "
              f"{up['infer']:.2f}x")
    fastest = max(r["train"] for r in results["models"].values())
    # the matmul rate again, after the models: how much the machine's speed moved meanwhile
    results["matmul_gflops_after"] = matmul_flops_per_s(device) / 1e9
    print(f"\nmatmul after the models: {results['matmul_gflops_after']:.0f} GFLOP/s (a shared "
          "machine: ratios are only comparable within one run)")
    # what bf16 products offer here (AMX, AVX512-BF16, tensor cores; emulated elsewhere)
    results["matmul_bf16_gflops"] = matmul_flops_per_s(device, dtype=torch.bfloat16) / 1e9
    print(f"matmul in bf16: {results['matmul_bf16_gflops']:.0f} GFLOP/s, "
          f"{results['matmul_bf16_gflops'] / results['matmul_gflops_after']:.2f}x float32's")
    print(f"loader, one core: {results['loader_one_core']:.0f} segments/s = "
          f"{results['loader_one_core'] / fastest:.1f}x what the fastest training consumes")
    with open(args.json, "w") as fh:
        json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
