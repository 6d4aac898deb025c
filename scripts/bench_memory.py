"""The allocator policy of learn/memory.py, measured: page faults and resident memory of DG
training steps at batch 128 x 256 points, each policy in a fresh process (glibc's default,
then learn.memory.keep_freed_memory). Prints a table, writes JSON.

    .venv/bin/python scripts/bench_memory.py [--steps 12] [--json bench_memory.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def steps(policy: str, count: int) -> list[dict]:
    """In this process: ``count`` DG training steps; per step seconds, minor faults, RSS."""
    import resource

    import psutil
    import torch

    from learn.memory import keep_freed_memory
    from learn.models import build_model
    from learn.rotations import geodesic_distance, rotvec_to_rotmat

    if policy == "keep":
        keep_freed_memory()
    torch.manual_seed(0)
    points, labels = torch.randn(128, 256, 3) * 0.05, torch.randn(128, 3)
    model = build_model("dg")
    optimiser = torch.optim.Adam(model.parameters(), 1e-3)
    out = []
    for _ in range(count):
        faults, start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt, time.perf_counter()
        loss = geodesic_distance(model.to_rotmat(model(points)), rotvec_to_rotmat(labels)).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        out.append({"seconds": time.perf_counter() - start,
                    "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults,
                    "rss_mb": psutil.Process().memory_info().rss / 2**20})
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=12)
    p.add_argument("--json", default="bench_memory.json")
    p.add_argument("--child", choices=("default", "keep"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(steps(args.child, args.steps)))
        return
    results = {}
    for policy in ("default", "keep"):
        done = subprocess.run([sys.executable, __file__, "--child", policy, "--steps",
                               str(args.steps)], capture_output=True, text=True, check=True,
                              cwd=ROOT)
        results[policy] = json.loads(done.stdout.splitlines()[-1])
    print(f"DG training, batch 128 x 256 points, {args.steps} steps a policy\n")
    print("| policy | faults, step 1 | faults a step, steps 5+ (max) | faults, last 3 steps | "
          "s a step, last 3 (mean) | RSS MB, last step |")
    print("|---|---|---|---|---|---|")
    for policy, rows in results.items():
        print(f"| {policy} | {rows[0]['faults']} | {max(r['faults'] for r in rows[4:])} | "
              f"{sum(r['faults'] for r in rows[-3:])} | "
              f"{sum(r['seconds'] for r in rows[-3:]) / 3:.2f} | {rows[-1]['rss_mb']:.0f} |")
    with open(args.json, "w") as fh:
        json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
