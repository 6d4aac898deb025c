"""The recipe comparison of docs/learning.md: train PN (and DG) with the paper's recipe and
with variants of the default one on the same small dataset, one run at a time, and score each
on one held-out test set (another seed) by occlusion bin.

    .venv/bin/sim-generate --objects drill --frames 600 --views-per-scene 5 \\
        --frames-per-shard 100 --modalities points --seed 0 --out study/train
    .venv/bin/sim-generate --objects drill --frames 200 --views-per-scene 5 \\
        --frames-per-shard 100 --modalities points --seed 1 --out study/test
    nice .venv/bin/python scripts/study_learning.py --train study/train --test study/test \\
        --runs study/runs [--quick]

Writes ``results.json`` in --runs, the plots into --plots (default docs/img) and the results
section of --doc (default docs/learning.md, between its study markers). ``--quick``: narrow
networks, few epochs, into a scratch document (a check that the script works, not a result).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from plot_run import plot_curves

from eval.binning import PAPER_BINS, bin_errors
from eval.evaluate import evaluate
from eval.sources import synthetic_test_set
from learn.memory import keep_freed_memory
from learn.train import Run, TrainConfig

BEGIN, END = "<!-- study:begin -->", "<!-- study:end -->"


@dataclass(frozen=True)
class Variant:
    """One training run of the comparison: a recipe and the settings it overrides."""

    name: str
    arch: str
    recipe: str
    overrides: dict = field(default_factory=dict)
    epochs_factor: float = 1.0  # DG: fewer epochs (it is ~8x slower per sample)

    def flags(self) -> str:
        extra = " ".join(f"--{k.replace('_', '-')} {v}" for k, v in self.overrides.items())
        return f"--arch {self.arch} --recipe {self.recipe} {extra}".strip()


VARIANTS = [
    Variant("paper", "pn", "paper"),
    Variant("paper + warm-up, cosine, clip", "pn", "paper",
            dict(schedule="cosine", warmup_epochs=2.0, clip_grad=1.0)),
    Variant("stable, axis-angle", "pn", "stable", dict(rotation_output="axis_angle")),
    Variant("stable (default)", "pn", "stable"),
    Variant("stable at lr 0.008", "pn", "stable", dict(lr=0.008)),
    Variant("DG, stable (default)", "dg", "stable", epochs_factor=0.34),
]


def score(checkpoint: Path, test_dir: Path) -> dict:
    """Held-out test errors (degrees) of a checkpoint: per paper bin n, mean, median, and
    accuracy at 10/20/30 degrees."""
    test = synthetic_test_set(test_dir, "drill")
    scores = evaluate([checkpoint], test)
    err = np.array([s.rot_err_deg for s in scores])
    occ = np.array([s.occlusion for s in scores])
    out = {}
    for stats, (label, lo, hi) in zip(bin_errors(err, occ, PAPER_BINS), PAPER_BINS):
        sel = err[(occ >= lo) & ((occ < hi) | (hi >= 1.0))]
        out[label] = {"n": stats.n, "mean": stats.mean, "median": stats.median,
                      **{f"acc{t}": float((sel < t).mean()) if len(sel) else math.nan
                         for t in (10, 20, 30)}}
    return out


def train(variant: Variant, train_dir: Path, run_dir: Path, epochs: int, size: dict) -> dict:
    config = TrainConfig.for_recipe(
        variant.recipe, object="drill", out=str(run_dir), data=str(train_dir), arch=variant.arch,
        epochs=max(1, round(epochs * variant.epochs_factor)), workers=0,
        resume=(run_dir / "last.pt").exists(), **{**variant.overrides, **size})
    start = time.perf_counter()
    history = Run(config).fit()
    return {"config": config.to_dict(), "history": history,
            "seconds": time.perf_counter() - start}


def plot(results: list[dict], path: Path) -> None:
    plot_curves([(r["name"], r["history"]) for r in results], path)


def markdown(results: list[dict], command: str, plot_rel: str) -> str:
    rows = [f"| run | flags | epochs | samples | {RUN_COLUMNS} |",
            "|---|---|---|---|" + "---|" * RUN_COLUMNS.count("|") + "---|"]
    for r in results:
        samples = sum(h["samples"] for h in r["history"])
        rows.append(f"| {r['name']} | `{r['flags']}` | {len(r['history'])} | {samples} | "
                    f"{run_cells(r)} |")
    return "\n".join([BEGIN, "", f"Command: `{command}`", "", test_set_note(results), "",
                      *rows, "", f"![learning curves]({plot_rel})", "", END])


RUN_COLUMNS = ("wall-clock (min) | val (deg) | low O mean / median | low O acc@10/20/30 | "
               "moderate O mean / median | moderate O acc@10/20/30")  # run_cells' headers


def run_cells(r: dict) -> str:
    """The table cells every study row ends with: wall-clock, val, then the held-out test
    errors at low and moderate O (mean / median, accuracy at 10/20/30 degrees)."""
    lo, mo = r["test"]["low"], r["test"]["moderate"]
    return (f"{r['seconds'] / 60:.1f} | {r['history'][-1]['val_error_deg']:.1f} | "
            f"{lo['mean']:.1f} / {lo['median']:.1f} | "
            f"{lo['acc10']:.2f} / {lo['acc20']:.2f} / {lo['acc30']:.2f} | "
            f"{mo['mean']:.1f} / {mo['median']:.1f} | "
            f"{mo['acc10']:.2f} / {mo['acc20']:.2f} / {mo['acc30']:.2f}")


def test_set_note(results: list[dict]) -> str:
    n_lo, n_mo = results[0]["test"]["low"]["n"], results[0]["test"]["moderate"]["n"]
    return (f"Held-out test set: {n_lo} segments at low O (< 0.2), {n_mo} at moderate O "
            "(>= 0.2). Errors in degrees; accuracy = fraction below 10/20/30 degrees; val = "
            "the last epoch's mean error on the held-out shards of the training set.")


def relative_to_doc(path: Path, doc: Path) -> str:
    """``path`` as the Markdown file ``doc`` links it: relative to doc's folder where it can be."""
    try:
        return str(path.resolve().relative_to(doc.resolve().parent))
    except ValueError:
        return str(path)


def write_section(doc: Path, section: str, begin: str = BEGIN, end: str = END) -> None:
    """Replace the section of ``doc`` between the markers ``begin`` and ``end`` (with which
    ``section`` starts and ends), or append it."""
    text = doc.read_text() if doc.exists() else "# Learning\n"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        text = head + section + rest.split(end, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    doc.write_text(text)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", type=Path, required=True, help="training dataset (sim-generate)")
    p.add_argument("--test", type=Path, required=True, help="held-out test set (another seed)")
    p.add_argument("--runs", type=Path, required=True, help="folder for the runs")
    p.add_argument("--epochs", type=int, default=30, help="PN epochs (DG: a third)")
    p.add_argument("--width", type=float, default=0.5, help="channel multiplier of every run")
    p.add_argument("--points", type=int, default=128, help="points per segment")
    p.add_argument("--only", nargs="*", help="run only the variants with these names")
    p.add_argument("--doc", type=Path, default=Path("docs/learning.md"))
    p.add_argument("--plots", type=Path, default=Path("docs/img"))
    p.add_argument("--quick", action="store_true", help="tiny networks, 2 epochs, scratch doc")
    args = p.parse_args()
    keep_freed_memory()  # as learn-train does
    if args.quick:
        args.epochs = 2
        args.doc = args.runs / "learning_quick.md"
        args.plots = args.runs
    size = dict(width=args.width, points=args.points)
    if args.quick:
        size = dict(width=0.25, points=64, batch_size=32)
    args.runs.mkdir(parents=True, exist_ok=True)
    saved = args.runs / "results.json"
    results = {r["name"]: r for r in json.loads(saved.read_text())} if saved.exists() else {}
    for v in VARIANTS:
        if args.only and v.name not in args.only:
            continue
        if v.name in results and not args.quick:
            continue  # done in an earlier invocation (runs one at a time, resumable)
        run_dir = args.runs / v.name.replace(" ", "_").replace(",", "").replace("(", "") \
            .replace(")", "").replace("+", "plus").replace(".", "")
        print(f"== {v.name}: {v.flags()}", flush=True)
        r = train(v, args.train, run_dir, args.epochs, size)
        r.update(name=v.name, flags=v.flags(), test=score(run_dir / "best.pt", args.test))
        results[v.name] = r
        saved.write_text(json.dumps(list(results.values()), indent=1))
        print(f"   {r['seconds'] / 60:.1f} min, test low O {r['test']['low']['mean']:.1f}, "
              f"moderate {r['test']['moderate']['mean']:.1f} deg", flush=True)
    ordered = [results[v.name] for v in VARIANTS if v.name in results]
    plot_path = args.plots / "learning_recipes.png"
    plot(ordered, plot_path)
    command = (f"scripts/study_learning.py --train {args.train} --test {args.test} "
               f"--runs {args.runs} --epochs {args.epochs} --width {args.width} "
               f"--points {args.points}" + (" --quick" if args.quick else ""))
    write_section(args.doc, markdown(ordered, command, relative_to_doc(plot_path, args.doc)))
    print(f"study: {len(ordered)} runs; {args.doc}, {plot_path}")


if __name__ == "__main__":
    main()
