"""The kernels behind learn/models.py's written-out gradients, timed against what they replace
(CPU time, one thread, the shapes of batch 128 x 256 points). Prints a table, writes JSON.

    .venv/bin/python scripts/bench_kernels.py [--json bench_kernels.json]

- pooled-layer backward (DG's fuse layer, Cin 512 -> 1024): ``LinearMaxOverPoints``'
  embedding_bag sums against a gather / scatter over a (B, C, Cin) product;
- EdgeConv's neighbour max backward (256 channels, k = 10): ``NeighbourMax``'s scatter_add_
  against torch's own embedding_bag max backward;
- the neighbour max forward against the neighbour sum forward (embedding_bag max / sum mode).
"""

from __future__ import annotations

import argparse
import json
import time

import torch
from torch.nn import functional as F

from learn.models import LinearMaxOverPoints, NeighbourGraph, NeighbourMax


def cpu_ms(fn, repeats: int = 4) -> float:
    fn()
    start = time.process_time()
    for _ in range(repeats):
        fn()
    return 1000 * (time.process_time() - start) / repeats


def pooled_backward() -> tuple[float, float]:
    B, N, cin, C = 128, 256, 512, 1024
    x = torch.randn(B, N, cin, requires_grad=True)
    w = torch.randn(C, cin, requires_grad=True)
    grad = torch.randn(B, C)
    index = (x.detach() @ w.detach().T).max(dim=1).indices

    def gather_scatter():  # the previous form
        idx = index[:, :, None].expand(B, C, cin)
        torch.zeros_like(x).scatter_add_(1, idx, grad[:, :, None] * w.detach())
        (grad[:, :, None] * x.detach().gather(1, idx)).sum(0)

    def written_out():
        LinearMaxOverPoints.apply(x, w).backward(grad)

    forward = cpu_ms(lambda: LinearMaxOverPoints.apply(x, w))  # counted in written_out
    return cpu_ms(gather_scatter), cpu_ms(written_out) - forward


def neighbour_max() -> dict[str, float]:
    rows, k, C = 128 * 256, 10, 256
    b = torch.randn(rows, C, requires_grad=True)
    graph = NeighbourGraph(torch.randint(0, rows, (rows, k)))
    grad = torch.randn(rows, C)
    with torch.no_grad():
        fwd_max = cpu_ms(lambda: F.embedding_bag(graph.index, b, mode="max"))
        fwd_sum = cpu_ms(lambda: F.embedding_bag(graph.index, b, mode="sum"))
    torch_bwd = cpu_ms(lambda: F.embedding_bag(graph.index, b, mode="max").backward(grad))
    ours_bwd = cpu_ms(lambda: NeighbourMax.apply(b, graph).backward(grad))
    return {"torch max fwd+bwd": torch_bwd, "NeighbourMax fwd+bwd": ours_bwd,
            "max fwd": fwd_max, "sum fwd": fwd_sum}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", default="bench_kernels.json")
    args = p.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(1)
    old, new = pooled_backward()
    nm = neighbour_max()
    rows = [("pooled-layer backward, (128, 256, 512) x (1024, 512): gather/scatter (before)", old),
            ("same: embedding_bag sums (LinearMaxOverPoints, now)", new),
            ("neighbour max forward + backward, (32768, 256), k 10: torch embedding_bag (before)",
             nm["torch max fwd+bwd"]),
            ("same: NeighbourMax (scatter_add_ backward, now)", nm["NeighbourMax fwd+bwd"]),
            ("neighbour max forward alone (embedding_bag max mode)", nm["max fwd"]),
            ("neighbour sum forward alone (embedding_bag sum mode)", nm["sum fwd"])]
    print("CPU ms per call, one thread\n\n| kernel | ms |\n|---|---|")
    for name, ms in rows:
        print(f"| {name} | {ms:.0f} |")
    with open(args.json, "w") as fh:
        json.dump(dict(rows), fh, indent=1)


if __name__ == "__main__":
    main()
