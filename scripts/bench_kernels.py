"""The kernels behind learn/fused.py's fused forms, timed against what they replace (CPU
time, one thread, the shapes of batch 128 x 256 points). Prints a table, writes JSON.

    .venv/bin/python scripts/bench_kernels.py [--json bench_kernels.json]

- pooled-layer backward (DG's fuse layer, Cin 512 -> 1024): ``LinearMaxOverPoints``'
  embedding_bag sums against a gather / scatter over a (B, C, Cin) product;
- the pooled layer's forward (PN's, Cin 128 -> 1024): the whole (B, N, C) product then its
  max, against ``linear_max_over_points``' cache-sized chunks;
- EdgeConv's max over neighbours with batch norm and LeakyReLU, forward and backward (256
  channels, k = 10, the kNN graph of random points): torch (embedding_bag's max mode, then the
  affine map and the activation, autograd) against learn/kernels.py's C kernels;
- the kNN (64 channels, k = 10) and the sort of 327,680 graph entries into bags: torch against
  C.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from learn import kernels
from learn.fused import LinearMaxOverPoints, linear_max_over_points
from learn.memory import keep_freed_memory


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


def pooled_forward() -> tuple[float, float]:
    x, w = torch.randn(128, 256, 128), torch.randn(1024, 128)
    with torch.no_grad():
        return (cpu_ms(lambda: (x @ w.T).amax(1)),
                cpu_ms(lambda: linear_max_over_points(x, w, with_index=False)))


def per_backend(fn) -> dict[str, float]:
    """CPU ms of fn with each of learn/kernels.py's backends."""
    times = {}
    for backend in ("torch", "c"):
        kernels.set_backend(backend)
        times[backend] = cpu_ms(fn)
    kernels.set_backend("auto")
    return times


def edge_layer() -> dict[str, float]:
    B, N, k, C = 128, 256, 10, 256
    index = (kernels.knn(torch.randn(B, N, 16), k) + (torch.arange(B) * N)[:, None, None])
    index = index.reshape(B * N, k)
    a, b = (torch.randn(B * N, C, requires_grad=True) for _ in range(2))
    scale, shift = torch.rand(C) + 0.5, torch.randn(C)
    grad = torch.randn(B * N, C)
    return per_backend(lambda: kernels.edge_layer(a, b, index, scale, shift, 0.2).backward(grad))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", default="bench_kernels.json")
    args = p.parse_args()
    keep_freed_memory()  # as learn-train does
    torch.manual_seed(0)
    torch.set_num_threads(1)
    old, new = pooled_backward()
    whole, chunked = pooled_forward()
    edge = edge_layer()
    x = torch.randn(128, 256, 64)
    knn = per_backend(lambda: kernels.knn(x, 10))
    targets = torch.randint(0, 128 * 256, (128 * 256 * 10,))
    bags = per_backend(lambda: kernels.bags_by_row(targets, 128 * 256))
    rows = [("pooled-layer backward, (128, 256, 512) x (1024, 512): gather/scatter (before)", old),
            ("same: embedding_bag sums (LinearMaxOverPoints, now)", new),
            ("pooled-layer forward, (128, 256, 128) x (1024, 128): whole product, then max", whole),
            ("same: in cache-sized chunks (linear_max_over_points, now)", chunked),
            ("EdgeConv max + batch norm + LeakyReLU, forward + backward, (32768, 256), k 10: "
             "torch", edge["torch"]),
            ("same: C (learn/kernels.py, now)", edge["c"]),
            ("kNN, (128, 256, 64), k 10: torch baddbmm + topk", knn["torch"]),
            ("same: bmm + C nearest_k (now)", knn["c"]),
            ("327,680 graph entries into bags: torch sort + searchsorted", bags["torch"]),
            ("same: C counting sort (now)", bags["c"])]
    print("CPU ms per call, one thread\n\n| kernel | ms |\n|---|---|")
    for name, ms in rows:
        print(f"| {name} | {ms:.0f} |")
    with open(args.json, "w") as fh:
        json.dump(dict(rows), fh, indent=1)


if __name__ == "__main__":
    main()
