"""float32 against bf16 training (``--precision``, learn/precision.py): learning curves of one
network with two seeds each, and each run's error on one held-out test set.

    .venv/bin/python -m studies.04_bf16_products.study_precision \\
        --train data/drill_train --test data/drill_test \\
        --runs study/precision [--arch pn] [--epochs 8] [--limit 3000]

The curves are the validation error per epoch (each seed holds out its own shards, the same
for both precisions); the verdict compares the test errors: bf16 "within the seed spread"
when its mean over the seeds differs from float32's by no more than float32's two seeds differ
from each other, else outside it, below or above. Writes results.json in --runs (a rerun
skips the runs done), the plot into --plots and the section of --doc between its precision
markers.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eval.evaluate import evaluate  # noqa: E402
from eval.markdown import replace_section  # noqa: E402
from eval.testsets import synthetic_test_set  # noqa: E402
from learn.config import TrainConfig  # noqa: E402
from learn.memory import keep_freed_memory  # noqa: E402
from learn.train import Run  # noqa: E402
from studies.common import relative_to_doc  # noqa: E402

BEGIN, END = "<!-- precision:begin -->", "<!-- precision:end -->"
SEEDS = (0, 1)
PRECISIONS = ("fp32", "bf16")


def run_one(args, precision: str, seed: int) -> dict:
    out = args.runs / f"{args.arch}_{precision}_s{seed}"
    config = TrainConfig.for_recipe(
        "stable", object="drill", out=str(out), data=str(args.train), arch=args.arch,
        epochs=args.epochs, limit=args.limit, seed=seed, precision=precision, workers=0,
        resume=(out / "last.pt").exists())
    start = time.perf_counter()
    history = Run.create(config).fit()
    seconds = time.perf_counter() - start
    test = synthetic_test_set(args.test, "drill")
    errors = np.array([s.rot_err_deg for s in evaluate([out / "last.pt"], test)])
    return {"precision": precision, "seed": seed, "history": history, "seconds": seconds,
            "test_mean_deg": float(errors.mean()), "test_cases": len(errors)}


def verdict(results: list[dict]) -> tuple[str, float, float]:
    """(text, float32's seed spread, bf16's mean minus float32's), degrees of test error."""
    by = {p: [r["test_mean_deg"] for r in results if r["precision"] == p] for p in PRECISIONS}
    spread = abs(by["fp32"][0] - by["fp32"][1])
    gap = float(np.mean(by["bf16"]) - np.mean(by["fp32"]))
    if abs(gap) <= spread:
        return "within the seed-to-seed spread", spread, gap
    side = "below" if gap < 0 else "above"
    return f"outside the seed-to-seed spread, {side} float32's", spread, gap


def plot(results: list[dict], path: Path, arch: str) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    for r in results:
        epochs = [h["epoch"] for h in r["history"]]
        val = [h["val_error_deg"] for h in r["history"]]
        ax.plot(epochs, val, color="C0" if r["precision"] == "fp32" else "C3",
                linestyle="-" if r["seed"] == 0 else "--",
                label=f"{r['precision']}, seed {r['seed']}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("validation error (deg)")
    ax.set_yscale("log")
    ax.set_title(f"{arch.upper()}: float32 against bf16 products, two seeds each")
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def section(results: list[dict], args, image: str) -> str:
    text, spread, gap = verdict(results)
    rows = "\n".join(
        f"| {r['precision']} | {r['seed']} | {r['history'][-1]['val_error_deg']:.2f} "
        f"| {r['test_mean_deg']:.2f} | {r['seconds'] / 60:.1f} |" for r in results)
    return (f"{args.arch.upper()}, {args.epochs} epochs on the first {args.limit} "
            f"training segments of `{args.train.name}`, tested on all {results[0]['test_cases']}"
            f" target segments of `{args.test.name}` "
            f"(`python -m studies.04_bf16_products.study_precision --arch {args.arch} "
            f"--epochs {args.epochs} --limit "
            f"{args.limit}`):\n\n| precision | seed | last val error (deg) | test mean error "
            f"(deg) | minutes |\n|---|---|---|---|---|\n{rows}\n\nbf16's test error is "
            f"{gap:+.2f} degrees from float32's (mean of the seeds); float32's seeds differ by "
            f"{spread:.2f}: **{text}**.\n\n![{image}]({image})")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", type=Path, required=True)
    p.add_argument("--test", type=Path, required=True)
    p.add_argument("--runs", type=Path, required=True)
    p.add_argument("--arch", default="pn", choices=["pn", "dg"])
    p.add_argument("--epochs", type=int, default=8)
    p.add_argument("--limit", type=int, default=3000)
    p.add_argument("--doc", type=Path, default=Path(__file__).with_name("README.md"))
    p.add_argument("--plots", type=Path, default=Path("docs/img"))
    args = p.parse_args()
    keep_freed_memory()
    args.runs.mkdir(parents=True, exist_ok=True)
    store = args.runs / "results.json"
    done = json.loads(store.read_text()) if store.exists() else []
    for precision in PRECISIONS:
        for seed in SEEDS:
            if any(r["precision"] == precision and r["seed"] == seed for r in done):
                continue
            done.append(run_one(args, precision, seed))
            store.write_text(json.dumps(done, indent=1))
    done.sort(key=lambda r: (PRECISIONS.index(r["precision"]), r["seed"]))
    image = f"precision_{args.arch}.png"
    plot(done, args.plots / image, args.arch)
    text = section(done, args, relative_to_doc(args.plots / image, args.doc))
    replace_section(args.doc, text, BEGIN, END)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
